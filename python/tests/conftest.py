"""Shared fixtures of the Python package's tests: the repository, the CLI `uav-erg`
and the core's step reference (`python/examples/step_reference.rs`), both brought up
to date once per session with cargo (the installed `uav_erg` package is what is
tested against them: scripts/test-python.sh reinstalls it first)."""

from __future__ import annotations

import json
import os
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "scenarios" / "paper.toml"


@lru_cache(maxsize=1)
def target_dir() -> Path:
    if os.environ.get("CARGO_TARGET_DIR"):
        return Path(os.environ["CARGO_TARGET_DIR"])
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--locked"],
        cwd=REPO, check=True, capture_output=True, text=True,
    ).stdout
    return Path(json.loads(meta)["target_directory"])


def _cargo_build(*args: str) -> None:
    # as maturin builds the extension module: pyo3's build configuration is then the
    # same, and is not rebuilt between `pip install ./python` and these builds
    env = {**os.environ, "PYO3_BUILD_EXTENSION_MODULE": "1"}
    subprocess.run(["cargo", "build", "--release", "--locked", "-q", *args], cwd=REPO, check=True, env=env)


@lru_cache(maxsize=1)
def cli() -> Path:
    """The `uav-erg` binary, built from this checkout."""
    _cargo_build("-p", "uav-erg-harness", "--bin", "uav-erg")
    return target_dir() / "release" / "uav-erg"


@lru_cache(maxsize=1)
def step_reference() -> Path:
    _cargo_build("-p", "uav-erg-python", "--example", "step_reference")
    return target_dir() / "release" / "examples" / "step_reference"


def run_cli(*args: str | os.PathLike, check: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run([str(cli()), *map(str, args)], cwd=REPO, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"uav-erg {args} failed ({p.returncode}): {p.stderr}")
    return p


def cli_error(*args: str | os.PathLike) -> str:
    """The one-line message `uav-erg` prints for a failing command (exit code 2)."""
    p = run_cli(*args, check=False)
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    prefix = "uav-erg: error: "
    lines = [l for l in p.stderr.splitlines(keepends=True)]
    start = next(i for i, l in enumerate(lines) if l.startswith(prefix))
    text = "".join(lines[start:])[len(prefix):]
    assert text.endswith("\n")
    return text[:-1]  # the newline eprintln! adds


@pytest.fixture(scope="session")
def paper_path() -> Path:
    return PAPER
