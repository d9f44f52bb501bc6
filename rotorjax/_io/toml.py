"""Reading a TOML spec file, with errors (and warnings) that name the file and the key."""

from __future__ import annotations

import tomllib
import warnings

from .paths import check_input_file


def load_toml(path: str, parse):
    """load_toml(path, parse) -> parse(data)

    Read the TOML file ``path`` and validate it with ``parse`` (one of the spec parsers:
    atlases, sweeps, basins, continuation, curves, clusters).

    **Arguments:**

    - `path`: the TOML file.
    - `parse`: the parser of its kind of spec, given the parsed dict.

    **Returns:**

    What ``parse`` returns.

    **Raises:**

    ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file for invalid
    TOML, or for a rejected spec: the parser's message after ``"<path>: "`` (every problem
    of the spec, each naming its key). A warning of the parser (an old key name) is issued
    again with the file name in front.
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
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            return parse(data)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    finally:
        for w in caught:
            warnings.warn(f"{path}: {w.message}", w.category, stacklevel=3)
