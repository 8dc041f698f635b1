"""One-line messages for configuration errors: the failing key path and value of every error
pydantic reports, the union branch that matches the input's kind, and the allowed keys of a
section for an unknown key (used by ``casadi_wake.config.schema``)."""

from __future__ import annotations

import typing
from typing import Any

from pydantic import BaseModel, ValidationError


def value_text(v: Any) -> str:
    """A value as the user's TOML/YAML spells it: strings in double quotes (so ``"0.05"``
    and ``0.05`` differ), numbers plain, lists in brackets; cut at 60 characters."""
    from ..runs.messages import words

    def text(x):
        if isinstance(x, str):
            return '"' + x + '"'
        if isinstance(x, (list, tuple)):
            return "[" + ", ".join(text(i) for i in x) + "]"
        if isinstance(x, dict):
            return "{" + ", ".join(f"{k} = {text(i)}" for k, i in x.items()) + "}"
        return words(x)

    s = text(v)
    return s if len(s) <= 60 else s[:57] + "..."


class ConfigError(ValueError):
    """A configuration that cannot run; the message is one line naming key path and value."""


class _Schema:
    def __init__(self, root, sections: dict, models: set, branches: set):
        self.root, self.sections, self.models, self.branches = root, sections, models, branches

    def is_branch(self, seg) -> bool:
        """A union-branch tag in an error location (not a config key)."""
        s = str(seg)
        return s in self.branches or s.startswith(("literal[", "function-", "list[", "union["))

    def allowed_keys(self, path, tag: str = "") -> list[str]:
        """The keys allowed at ``path`` (a list of keys/indices), or [] if unknown."""
        model: Any = self.root
        for seg in [p for p in path if not isinstance(p, int)] + ([tag] if tag else []):
            if seg == tag and tag:
                model = self.sections.get(tag, model)
                continue
            field = getattr(model, "model_fields", {}).get(seg)
            if field is None:
                return []
            todo, found = [field.annotation], None
            while todo and found is None:
                a = todo.pop()
                if isinstance(a, type) and issubclass(a, BaseModel):
                    found = a
                else:
                    todo.extend(typing.get_args(a))
            if found is None:
                return []
            model = found
        return sorted(getattr(model, "model_fields", {}))

    def input_at(self, exc: ValidationError, path: list):
        for err in exc.errors():
            if list(err["loc"][:len(path)]) == path and len(err["loc"]) > len(path) and \
                    self.is_branch(err["loc"][len(path)]):
                return err.get("input")
        return None


def _labelled(key: str, labels: dict | None) -> str | None:
    """The label of a key path (or of the key it is an element of: ``a.b.0`` is ``a.b``'s)."""
    for path, label in (labels or {}).items():
        if key == path or key.startswith(path + "."):
            return label
    return None


def format_errors(exc: ValidationError, where: str, root, sections: dict, models: set,
                  branches: set, labels: dict | None = None) -> str:
    """``where: key = value: message; ...`` for the errors of ``exc`` (``root`` the top-level
    model, ``sections`` section classes by name, ``models`` the union branches that are
    sections, ``branches`` every union-branch tag); a key with a label (``labels``, e.g. the
    flag that gave it) is named by it, and an error whose every key has one carries no
    ``where``."""
    sc = _Schema(root, sections, models, branches)
    chosen: dict[str, list[str]] = {}
    for err in exc.errors():
        loc = list(err["loc"])
        cut = next((i for i, seg in enumerate(loc) if sc.is_branch(seg)), len(loc))
        path, branch = loc[:cut], [seg for seg in loc[cut:] if not sc.is_branch(seg)]
        tag = str(loc[cut]) if cut < len(loc) else ""
        key = ".".join(map(str, path)) or "(top level)"
        if tag:  # a union: keep the branch that matches the input's kind
            full = ".".join(map(str, path + branch))
            wants_model = isinstance(sc.input_at(exc, path), dict)
            if wants_model != (tag in models):
                chosen.setdefault(key, [])
                continue
            key = full or key
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            allowed = sc.allowed_keys(path + branch[:-1] if tag else loc[:-1], tag)
            msg = "unknown key" + (f"; allowed {', '.join(allowed)}" if allowed else "")
        val = err.get("input")
        shown = _labelled(key, labels) or key
        text = (f"{shown}: {msg}" if isinstance(val, dict) else
                f"{shown} = {value_text(val)}: {msg}")
        chosen.setdefault(key, []).append(text)
    parts = [t for texts in chosen.values() for t in texts[:1]]
    if chosen and all(_labelled(k, labels) for k in chosen):
        return "; ".join(parts)
    return f"{where}: " + "; ".join(parts or ["invalid configuration"])
