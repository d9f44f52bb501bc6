"""The errors of a spec, collected: every parser reports all that is wrong with a spec at
once, in one ``ValueError``, instead of the first thing it meets.

A parser runs in a *scope* (:func:`reports_all`, or :func:`collecting` for a part of one):
the problems found inside it are gathered, and when it ends with any, one :class:`SpecError`
lists them all, each naming its key::

    3 errors:
      grid.B0: must be a number, got '0.05'
      integration.rtol: must be > 0, got -1.0
      analysis.lyapunov: must be one of ('none', 'largest', 'spectrum'), got 'all'

(:func:`rotorjax._io.load_toml` puts the file name in front: ``spec.toml: 3 errors: ...``.)
Three calls say what a problem does to the checks after it:

- :func:`report`: a problem that leaves the rest meaningful (an unknown key): noted, and the
  parser goes on;
- :func:`spec_error`: a problem that ends the check it is in (a value of the wrong type: what
  was to be checked of it cannot be); it ends the enclosing :func:`checking` block (or, with
  none, the scope), and the parser goes on after that block;
- :func:`stop_if_errors`: the parser is about to combine what it has checked (build the
  result, compare two keys); if anything failed so far, the scope ends there.

A scope nested in another (a table parser called by a spec parser) hands its problems to the
enclosing one. Called outside any scope, :func:`report` and :func:`spec_error` raise at once.
"""

from __future__ import annotations

import contextlib
import functools
from contextvars import ContextVar
from typing import NoReturn


class SpecError(ValueError):
    """Everything wrong with a spec (or with a part of it): ``problems``, each a ``(where,
    message)`` pair (``where`` the key, e.g. ``"grid.B0"``, ``""`` for the spec as a whole).
    Its text is the one problem, ``"where: message"``, or ``"N errors:"`` and one indented
    line per problem."""

    def __init__(self, problems):
        self.problems = tuple(problems)
        super().__init__(format_problems(self.problems))


def _line(where: str, message: str) -> str:
    return f"{where}: {message}" if where else message


def format_problems(problems) -> str:
    """The text of a list of ``(where, message)`` problems (see :class:`SpecError`)."""
    if len(problems) == 1:
        return _line(*problems[0])
    lines = (f"  {_line(w, m)}".replace("\n", "\n    ") for w, m in problems)
    return f"{len(problems)} errors:\n" + "\n".join(lines)


class _Stop(Exception):
    """Ends a scope whose problems are already noted (:func:`stop_if_errors`)."""


#: The problems of the innermost open scope (None: no scope open, problems raise at once).
_SCOPE: ContextVar[list | None] = ContextVar("rotorjax_spec_problems", default=None)


def spec_error(where: str, message: str) -> NoReturn:
    """A problem that ends the check it is found in (see the module docstring).

    **Arguments:**

    - `where`: the key (``"grid.B0"``); `message`: what is wrong with it.

    **Raises:**

    Always a :class:`SpecError` (a ``ValueError``) of this one problem.
    """
    raise SpecError([(where, message)])


def report(where: str, message: str) -> None:
    """A problem after which the checks go on (an unknown key): noted in the open scope, or
    raised at once (:func:`spec_error`) when no scope is open."""
    problems = _SCOPE.get()
    if problems is None:
        spec_error(where, message)
    problems.append((where, message))


def _absorb(problems: list, err: ValueError, where: str) -> None:
    if isinstance(err, SpecError):
        problems.extend(err.problems)
    else:  # a ValueError of the library below (a Params or Integrator check)
        problems.append((where, str(err)))


@contextlib.contextmanager
def checking(where: str = ""):
    """One check of a spec: a :class:`SpecError` (or ``ValueError``, then named ``where``)
    raised inside it is noted in the open scope and ends only this block; the parser goes
    on after it. Outside any scope, the error passes through."""
    problems = _SCOPE.get()
    if problems is None:
        yield
        return
    try:
        yield
    except ValueError as err:
        _absorb(problems, err, where)


def checked(parse, *args, **kwargs):
    """``parse(*args, **kwargs)`` as one check (:func:`checking`): its result, or ``None``
    when it fails (its problems noted in the open scope)."""
    with checking():
        return parse(*args, **kwargs)
    return None


def stop_if_errors() -> None:
    """End the open scope here if it has problems (what follows needs the checked values)."""
    if _SCOPE.get():
        raise _Stop


@contextlib.contextmanager
def collecting():
    """A scope: the problems found inside are gathered; at its end, if there are any, one
    :class:`SpecError` lists them all (see the module docstring)."""
    problems: list = []
    token = _SCOPE.set(problems)
    try:
        yield
    except _Stop:
        pass
    except ValueError as err:
        _absorb(problems, err, "")
    finally:
        _SCOPE.reset(token)
    if problems:
        raise SpecError(problems) from None


def reports_all(parse):
    """Decorate a parser so that it runs in its own scope (:func:`collecting`): it raises
    one :class:`SpecError` listing every problem it found, or returns its result."""

    @functools.wraps(parse)
    def wrapper(*args, **kwargs):
        with collecting():
            return parse(*args, **kwargs)

    return wrapper
