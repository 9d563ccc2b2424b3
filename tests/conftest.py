"""Test-wide settings.

Under CI (CI set in the environment) hypothesis runs derandomized: the same
examples on every run, so a red build always reproduces. Locally it explores
new examples each run and keeps the failures it finds in .hypothesis/.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


# Parallel runs (pytest-xdist, ``-n auto --dist loadgroup`` in pyproject.toml):
# each test goes to a worker with the others that share its expensive
# fixtures, so a module-scoped plan is built once, not once per worker.
# The unit is the module, or the module and the parameter of a module-scoped
# parametrised fixture (one bundled example each); the SITL tests all share
# one group, since every SITL listens on the same TCP ports.
SITL_MODULES = {"test_sitl_flight", "test_sitl_upload"}


def _group(item) -> str:
    module = item.module.__name__.rpartition(".")[2]
    if module in SITL_MODULES:
        return "sitl"
    callspec = getattr(item, "callspec", None)
    if callspec is None:
        return module
    shared = []
    for name, value in callspec.params.items():
        defs = item._fixtureinfo.name2fixturedefs.get(name, ())
        if defs and defs[-1].scope in ("module", "package", "session"):
            shared.append(f"{name}={callspec.id if len(callspec.params) == 1 else value}")
    return "::".join([module, *shared])


def pytest_collection_modifyitems(config, items):
    import pytest

    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))
