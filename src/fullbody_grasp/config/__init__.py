"""Typed configuration (see ``schema``) and the strict loader."""
from .loader import ConfigError, available, dump_config, load_config, replace, to_dict
from .schema import Config

__all__ = ["Config", "ConfigError", "available", "dump_config", "load_config", "replace", "to_dict"]
