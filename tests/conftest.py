import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

PAPER_CASE_NAMES = ("paper-1", "paper-2", "paper-3")


def load_paper_cases():
    """The paper's three examples, from their one definition: ``cases/paper-{1,2,3}.toml``."""
    from benchmark.cases.casefile import load_case

    return {name: load_case(ROOT / "cases" / f"{name}.toml") for name in PAPER_CASE_NAMES}


@pytest.fixture(scope="session")
def paper_cases():
    """The paper's three examples (Tanygin, Examples), read from ``cases/*.toml``."""
    return load_paper_cases()


# ---------------------------------------------------------------------------------------------
# Law plug-ins: what a test sees must not depend on what is installed in the environment
# ---------------------------------------------------------------------------------------------
#: The function the law registry calls to list the installed entry points of the group
#: ``slewbench.laws`` (module, attribute), and the registry's per-process caches of loaded
#: plug-ins and of warnings already given. This is the one place to retarget when the registry
#: moves them; the fixture fails loudly when the function is not where this says.
LAW_ENTRY_POINT_LISTER = ("solvers.laws.registry", "installed_entry_points")
LAW_REGISTRY_CACHES = ("_ENTRY_POINTS_LOADED", "_WARNED")


@pytest.fixture
def law_entry_points(monkeypatch):
    """Isolate a test from the law plug-ins installed in the environment.

    Within the test the registry lists only the entry points the test installs (none by
    default): a broken, slow or similarly named plug-in in the user's environment cannot
    change a default law set, a "did you mean" or a warning. The registry's caches of loaded
    plug-ins and of warnings given are empty for the test, so what it sees does not depend
    on the tests before it either.

    Returns ``install(name, value)``, which adds the entry point ``name = value`` (a
    ``"module:Class"`` string, loaded only when the law is asked for) and returns it.
    """
    import importlib
    from importlib.metadata import EntryPoint

    module_name, attribute = LAW_ENTRY_POINT_LISTER
    registry = importlib.import_module(module_name)
    original = getattr(registry, attribute, None)
    if not callable(original):
        pytest.fail(f"tests/conftest.py: {module_name}.{attribute} is not the registry's "
                    "entry-point listing any more; retarget LAW_ENTRY_POINT_LISTER")
    group = getattr(registry, "ENTRY_POINT_GROUP", "slewbench.laws")
    installed = {}

    def listed():
        return dict(installed)

    monkeypatch.setattr(registry, attribute, listed)
    package = importlib.import_module("solvers.laws")
    if getattr(package, attribute, None) is original:  # the package's re-export, too
        monkeypatch.setattr(package, attribute, listed)
    for cache in LAW_REGISTRY_CACHES:
        if hasattr(registry, cache):
            monkeypatch.setattr(registry, cache, type(getattr(registry, cache))())

    def install(name, value):
        installed[name] = EntryPoint(name=name, value=value, group=group)
        return installed[name]

    return install
