"""Shared fixtures: the repository root and the `render` tool to compare against."""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture
def render_tool() -> pathlib.Path:
    """The Rust `render` binary: $ISOPATH_RENDER_TOOL (set by .ci/run), else one built in
    target/ci or target/release of this checkout."""
    given = os.environ.get("ISOPATH_RENDER_TOOL")
    if given:
        path = pathlib.Path(given)
        assert path.is_file(), f"ISOPATH_RENDER_TOOL={given} does not exist"
        return path
    for profile in ("ci", "release"):
        path = ROOT / "target" / profile / "render"
        if path.is_file():
            return path
    found = shutil.which("render")
    if found is None:
        pytest.skip("no render tool: build it with cargo build --release -p isopath-examples --bin render")
    return pathlib.Path(found)
