"""Import a script of ``benches/`` as a module, for the tests of its parts."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

BENCHES = Path(__file__).resolve().parents[1] / "benches"


def bench_module(name: str) -> Iterator[ModuleType]:
    """Yield ``benches/<name>.py`` loaded as the module ``name``, then unload it (a generator
    for a pytest fixture). Registered while it loads: its dataclasses look their module up.
    ``benches/`` is on the path while it loads, as it is for the script run from there, so a
    study may import a sibling (``from bench_generalisation import ...``); the siblings it
    loads are unloaded with it."""
    before = set(sys.modules)
    spec = importlib.util.spec_from_file_location(name, BENCHES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    sys.path.insert(0, str(BENCHES))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHES))
    yield module
    for loaded in set(sys.modules) - before:
        origin = getattr(sys.modules[loaded], "__file__", None) or ""
        if loaded == name or Path(origin).parent == BENCHES:
            del sys.modules[loaded]
