"""The ops of the IR, one module each; OPS maps the `op` field of ir.json to its class.

OPS is not a list anyone edits: every module of this package but `base` is imported and its Op
subclasses are registered under their OP name, so adding an op is adding its module. An op's class
is imported from its module (`from spill_hls.ir.ops.<op> import <its class>`), the one way.
"""

import importlib
import pkgutil

from spill_hls.ir.ops.base import Op

#: A layer of the IR: an instance of one of the ops.
Layer = Op


def _discover() -> dict[str, type[Op]]:
    """{OP name: class} of the Op subclasses defined in this package's modules."""
    found: dict[str, type[Op]] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, Op) and obj.__module__ == module.__name__:
                if obj.OP in found:
                    raise TypeError(f"two ops named {obj.OP!r}: {found[obj.OP].__name__} and {obj.__name__}")
                found[obj.OP] = obj
    return found


OPS: dict[str, type[Op]] = _discover()

__all__ = ["OPS", "Layer", "Op"]
