"""Modules that are also their main function.

``symfall.simulate`` and ``symfall.fit`` are both a function of the public API and a submodule.
Importing the submodule (``import symfall.simulate``, or any ``from symfall.simulate import …``)
rebinds the package attribute to the module, which would make ``symfall.simulate(model, …)`` fail
with "'module' object is not callable" depending on what was imported before.  Giving the
module a ``__call__`` keeps the API the same whatever the import order.
"""

from __future__ import annotations

import sys
import types
from typing import Callable


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return self.__dict__["__symfall_call__"](*args, **kwargs)


def make_callable(module_name: str, function: Callable) -> None:
    """Make the module ``module_name`` callable as ``function``."""
    module = sys.modules[module_name]
    module.__symfall_call__ = function
    module.__class__ = _CallableModule
