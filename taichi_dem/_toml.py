"""TOML reading on every supported Python: the standard library's tomllib from 3.11,
the tomli package (the same parser, a dependency on 3.10) before."""
try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = ["tomllib"]
