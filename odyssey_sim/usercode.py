"""Import and call a user's code (``--controller mod:Class``, ``--vehicle mod:function``) with
its failures classified, one owner for both.

* a name that does not resolve (no such module, no such attribute, the wrong kind of object)
  is the user's *input*: :class:`~odyssey_sim.errors.InputError` (exit status 2);
* code that runs and fails (a syntax error in the module, an exception or ``sys.exit`` at its
  import, in a constructor or a builder function, or a result of the wrong type) is the user's
  *code*: :class:`~odyssey_sim.errors.UserCodeError` (exit status 3), one line naming the code,
  the call and the exception.

``KeyboardInterrupt`` and the CLI's termination exception (``BaseException`` subclasses that are
not ``SystemExit``) always propagate.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

from odyssey_sim.errors import InputError, UserCodeError

__all__ = ["call_user", "describe", "import_user_module", "split_reference"]


def describe(exc: BaseException) -> str:
    """``Type: message`` of an exception on one line (``sys.exit(2)`` for a SystemExit)."""
    if isinstance(exc, SystemExit):
        return f"called sys.exit({exc.code!r})"
    if isinstance(exc, SyntaxError):
        where = f"{os.path.basename(exc.filename or '?')}, line {exc.lineno}"
        return f"SyntaxError: {exc.msg} ({where})"
    text = " ".join(str(exc).split())
    if len(text) > 200:
        text = text[:197] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def split_reference(reference: object, what: str, parameter: str, form: str) -> tuple[str, str]:
    """``(module, attribute)`` of ``"package.module:Attribute"``; InputError otherwise."""
    if not isinstance(reference, str):
        raise InputError(f"{parameter} must be {form}, got {reference!r}", parameter)
    module_name, sep, attribute = reference.partition(":")
    if not sep or not module_name.strip() or not attribute.isidentifier():
        raise InputError(f"{parameter} must be {form}, got {reference!r}", parameter)
    return module_name.strip(), attribute


def _missing(exc: ImportError, module_name: str) -> bool:
    """Whether ``exc`` says ``module_name`` itself (or a parent package) does not exist, as
    opposed to an import inside the user's module failing."""
    missing = getattr(exc, "name", None)
    if not isinstance(exc, ModuleNotFoundError) or not missing:
        return False
    return module_name == missing or module_name.startswith(missing + ".")


def import_user_module(module_name: str, owner: str, parameter: str) -> ModuleType:
    """Import a user's module (the working folder is on the path, as for a console script).

    ``owner`` names the code in messages (``"controller 'mod:Cls'"``); ``parameter`` is what an
    InputError names."""
    # like uvicorn's --app-dir ".": a module in the working folder is found from a console
    # script too (whose sys.path starts at its bin folder, not at the working folder)
    if os.getcwd() not in sys.path:
        sys.path.append(os.getcwd())
    try:
        return importlib.import_module(module_name)
    except ImportError as exc:
        if _missing(exc, module_name):
            raise InputError(
                f"{owner}: cannot import {module_name!r} (no such module)", parameter
            ) from None
        raise UserCodeError(
            f"{owner}: importing module {module_name!r} raised {describe(exc)}",
            owner,
            "import",
        ) from None
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - the user's code, whatever it raised
        raise UserCodeError(
            f"{owner}: importing module {module_name!r} raised {describe(exc)}"
            if not isinstance(exc, SystemExit)
            else f"{owner}: importing module {module_name!r} {describe(exc)}",
            owner,
            "import",
        ) from None


def call_user(owner: str, call: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``; an exception or ``sys.exit`` in it is a UserCodeError naming
    ``owner`` and ``call``. An InputError the user's code raises on purpose stays one."""
    try:
        return fn(*args, **kwargs)
    except (InputError, UserCodeError):
        raise
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - the user's code, whatever it raised
        verb = "" if isinstance(exc, SystemExit) else "raised "
        raise UserCodeError(f"{owner}: {call} {verb}{describe(exc)}", owner, call) from None
