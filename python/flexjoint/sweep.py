"""``python -m flexjoint.sweep``: parameter sweeps on local cores or a Ray
cluster. The implementation and its documentation are in
``flexjoint._sweep``; :func:`flexjoint.sweep` is the function."""

import sys
import types

from ._sweep import main, sweep

__all__ = ["sweep", "main"]


class _CallableModule(types.ModuleType):
    """``flexjoint.sweep`` names both this module and the function
    :func:`flexjoint._sweep.sweep`: calling the module calls the function."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

if __name__ == "__main__":
    sys.exit(main())
