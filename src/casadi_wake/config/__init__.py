"""The one typed configuration of every command: sections parsed whole and checked before
any work (``schema``), one-line errors naming key path and value
(``errors``), TOML/YAML files read with bounds
(``files``) and the reference of every key
(``reference``)."""

from .errors import ConfigError
from .schema import RunConfig, load_config, parse

__all__ = ["ConfigError", "RunConfig", "load_config", "parse"]
