"""Reading a TOML spec file, with errors that name the file and the key."""

from __future__ import annotations

import tomllib

from .paths import check_input_file


def load_toml(path: str, parse):
    """load_toml(path, parse) -> parse(data)

    Read the TOML file ``path`` and validate it with ``parse`` (one of the spec parsers:
    atlases, sweeps, basins, continuation). A missing file, invalid TOML or a rejected key
    gives an error that names the file (and the key).
    """
    check_input_file(path, "spec file")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not valid TOML ({err})") from None
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not UTF-8 text, so not a TOML spec ({err.reason})") from None
    try:
        return parse(data)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
