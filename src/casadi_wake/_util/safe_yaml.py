"""YAML read as data with bounds: a size cap before parsing, aliases that may not expand past
a cap (a "billion laughs" file of nested ``&anchor`` / ``*alias`` is refused in milliseconds,
not expanded), and duplicate keys refused (YAML's last-one-wins would silently drop a value;
TOML refuses them too). Used for configuration files, FLORIS inputs and turbine YAMLs."""

from __future__ import annotations

from pathlib import Path

#: the largest configuration or FLORIS input read (bytes); a 1000-turbine FLORIS farm is
#: about 50 kB
MAX_BYTES = 4_000_000
#: the most values a file may hold once its aliases are expanded
MAX_VALUES = 200_000


class YamlInputError(ValueError):
    """A YAML (or TOML) input refused before or while parsing (one line naming the file)."""


def read_text(path, what: str, max_bytes: int = MAX_BYTES) -> str:
    """The text of ``path`` (UTF-8, a byte-order mark dropped), refused above ``max_bytes``
    before it is read; ``what`` names the file in the message ("config", "FLORIS input")."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise YamlInputError(f"{what} {path}: {(exc.strerror or str(exc)).lower()}") from None
    if size > max_bytes:
        raise YamlInputError(f"{what} {path} is {size / 1e6:.1f} MB; a {what} is read only up "
                             f"to {max_bytes / 1e6:g} MB: is it the right file?")
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise YamlInputError(f"{what} {path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise YamlInputError(f"{what} {path}: cannot read it "
                             f"({(exc.strerror or str(exc)).lower()})") from None


def check_yaml(text: str, where: str, max_values: int = MAX_VALUES) -> None:
    """Refuse YAML ``text`` whose aliases expand past ``max_values`` values or whose mappings
    repeat a key (``where`` begins the message); a syntax error is left to the parser."""
    import yaml

    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return                             # the caller's parser reports it in its words
    if root is None:
        return
    sizes: dict[int, int] = {}
    stack = [(root, False)]
    while stack:                           # expanded size of every node, children first
        node, done = stack.pop()
        if id(node) in sizes:
            continue
        kids = _children(node)
        if done:
            sizes[id(node)] = 1 + sum(sizes[id(k)] for k in kids)
            if sizes[id(node)] > max_values:
                raise YamlInputError(
                    f"{where}: its aliases (*name of an &name anchor) expand to more than "
                    f"{max_values:,} values (near line {node.start_mark.line + 1}); write the "
                    f"values out instead")
            continue
        if isinstance(node, yaml.MappingNode):
            _check_keys(node, where)
        stack.append((node, True))
        stack.extend((k, False) for k in kids if id(k) not in sizes)


def _children(node) -> list:
    import yaml

    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_keys(node, where: str) -> None:
    import yaml

    seen: dict = {}
    for key, _ in node.value:
        if not isinstance(key, yaml.ScalarNode) or key.value == "<<":
            continue
        name = key.value
        if name in seen:
            raise YamlInputError(f"{where}: the key {name} appears twice in one table (lines "
                                 f"{seen[name] + 1} and {key.start_mark.line + 1}); keep one")
        seen[name] = key.start_mark.line


def load_yaml(path, what: str):
    """The data of the YAML file ``path``, read with ``read_text`` and checked with
    ``check_yaml`` before ``yaml.safe_load``; a syntax error raises ``yaml.YAMLError``."""
    import yaml

    text = read_text(path, what)
    check_yaml(text, f"{what} {Path(path)}")
    return yaml.safe_load(text)


def check_yaml_file(path, what: str) -> None:
    """Refuse (``YamlInputError``) a YAML file that is too large, whose aliases expand
    past the cap or that repeats a key, before anything else reads it."""
    check_yaml(read_text(path, what), f"{what} {Path(path)}")
