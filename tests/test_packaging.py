"""A plain (non-editable) wheel carries the generated code, the C sources and the scenarios."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_contains_generated_code(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(tmp_path), str(ROOT)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = tmp_path.glob("f2bp_sym-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for want in ("f2bp_sym/_generated/f2bp_o2.c", "f2bp_sym/_generated/f2bp_o2.h",
                 "f2bp_sym/_generated/f2bp_o2_numpy.py", "f2bp_sym/_generated/__init__.py",
                 "f2bp_sym/runtime/core/csrc/f2bp_integrators.c",
                 "f2bp_sym/runtime/app/scenarios/didymos.toml"):
        assert want in names, want
