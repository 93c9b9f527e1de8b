"""Shared test configuration: the ``--slow`` switch, paths to shared data, and the rule for
missing inputs: :func:`require_shared` and :func:`require_c_compiler` skip locally but FAIL
under CI (``CI=true``), where a missing input would otherwise hide the tests that need it."""

from __future__ import annotations

import importlib.util
import os
import shutil
import textwrap
from pathlib import Path

import pytest
from scenario_texts import SMALL

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
DIDYMOS_DIR = SHARED / "shapes" / "didymos"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow", action="store_true", help="run tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--slow") or os.environ.get("F2BP_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow: runs in CI (CI=true) or with F2BP_SLOW=1 / --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def in_ci() -> bool:
    """True under CI (``CI`` set to ``true``/``1``, as CI services do)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def missing_input(reason: str) -> None:
    """Skip the calling test locally; fail it under CI, where the input must be there."""
    if in_ci():
        pytest.fail(f"{reason} (a failure under CI=true, a skip locally)")
    pytest.skip(reason)


def require_shared(path: Path) -> Path:
    """``path`` (shared data outside the repository, e.g. ../shared) or skip/fail."""
    if not path.exists():
        missing_input(f"shared data not found at {path} (../shared is absent)")
    return path


def require_c_compiler() -> str:
    """The C compiler (``$CC``, ``cc`` or ``gcc``) or skip/fail."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name.split()[0]):
            return name
    missing_input("no C compiler (CC, cc or gcc) on PATH")
    raise AssertionError("unreachable")  # pragma: no cover


@pytest.fixture(scope="session")
def didymos_dir() -> Path:
    """The shared Didymos shape model folder (skip locally / fail under CI when absent)."""
    require_shared(DIDYMOS_DIR / "Didymos_A_vert_met.csv")
    return DIDYMOS_DIR


#: a skip whose reason contains this phrase is legitimate under CI too (an environment state,
#: not a missing input), e.g. the fallback tests when the C libraries were prebuilt at install
CI_ALLOWED_SKIP = "allowed under CI"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Under CI (``CI=true``) a skip is a failure (a missing compiler, shared data, generated
    code or test dependency would otherwise hide the tests that need it), except the slow
    marker's skip and reasons containing :data:`CI_ALLOWED_SKIP`."""
    outcome = yield
    report = outcome.get_result()
    if not (in_ci() and report.skipped) or hasattr(report, "wasxfail"):
        return
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)
    if reason.startswith("Skipped: "):
        reason = reason[len("Skipped: "):]
    if reason.startswith("slow:") or CI_ALLOWED_SKIP in reason:
        return
    report.outcome = "failed"
    report.longrepr = f"skipped under CI=true, which is a failure: {reason}"


@pytest.fixture
def small(tmp_path: Path) -> Path:
    """The small scenario of :mod:`scenario_texts` written to ``tmp_path/small.toml``."""
    p = tmp_path / "small.toml"
    p.write_text(textwrap.dedent(SMALL))
    return p


def generated_numpy_module(order: int):
    """The generated NumPy module of ``order`` (``generated/f2bp_oN_numpy.py``), loaded by path
    (the files under test, not the installed package's copy)."""
    spec = importlib.util.spec_from_file_location(f"generated_numpy_o{order}",
                                                  ROOT / "generated" / f"f2bp_o{order}_numpy.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
