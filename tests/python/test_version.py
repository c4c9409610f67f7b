"""The package's version is the library's and the command's (project(VERSION))."""

import re

import reflecta
from conftest import SRC, run


def test_versions_agree():
    cmake = re.search(r"project\(reflecta VERSION ([0-9.]+)", (SRC / "CMakeLists.txt").read_text())
    pyproject = re.search(r'^version = "([0-9.]+)"', (SRC / "python" / "pyproject.toml").read_text(), re.M)
    command = run("--version").stdout.split()
    assert reflecta.library_version() == cmake.group(1)
    assert reflecta.__version__ == cmake.group(1)
    assert pyproject.group(1) == cmake.group(1)
    assert command == ["reflecta", cmake.group(1)]
