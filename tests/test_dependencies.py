"""One set of pins (constraints.txt) inside the ranges pyproject.toml declares, used by the
Makefile and environment.yml; the environment running the tests has those versions."""
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def pins() -> dict[str, str]:
    out = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            assert name.lower() not in out, f"{name} pinned twice"
            out[name.lower()] = version
    return out


def requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for extra in project["optional-dependencies"].values():
        reqs += [Requirement(r) for r in extra]
    return reqs


def test_every_dependency_has_one_pin_inside_its_range():
    p = pins()
    for req in requirements():
        assert req.name.lower() in p, f"{req.name} has a range in pyproject.toml but no pin in constraints.txt"
        assert not req.specifier or all(op != "==" for op in (s.operator for s in req.specifier)), \
            f"{req}: pyproject.toml takes ranges; the exact version belongs in constraints.txt"
        assert req.specifier.contains(Version(p[req.name.lower()]), prereleases=True), \
            f"constraints.txt pins {req.name}=={p[req.name.lower()]}, outside pyproject.toml's {req.specifier}"
    named = {r.name.lower() for r in requirements()}
    assert set(p) <= named, f"pinned but never required: {sorted(set(p) - named)}"


def test_installers_read_the_constraints_file():
    make = (ROOT / "Makefile").read_text()
    env = (ROOT / "environment.yml").read_text()
    assert "TORCH  := $(shell grep -m1 '^torch==' constraints.txt)" in make
    assert all("-c constraints.txt" in line for line in make.splitlines() if "$(PIP) install" in line and "-e" in line)
    assert "- -c constraints.txt" in env
    # no version written anywhere else
    for name, text in (("Makefile", make), ("environment.yml", env)):
        assert not re.search(r"[A-Za-z0-9_.-]+==\d", text), f"{name} pins a version itself"


def test_this_environment_has_the_pinned_versions():
    if Path(sys.prefix).resolve() != (ROOT / ".venv").resolve():
        pytest.skip("not the project's environment (.venv, made by make setup)")
    wrong = []
    for name, version in pins().items():
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue          # an extra this environment did not install (the notebook extra before `make lab`)
        if Version(have).public != Version(version).public:
            wrong.append(f"{name} {have} (constraints.txt: {version})")
    assert not wrong, f"installed versions differ from constraints.txt: {', '.join(wrong)}; run make setup"


def test_every_module_imports_on_its_own():
    """Each module can be the first of the project's imported (an import circle breaks only some
    orders): one interpreter imports each in turn, the project's modules forgotten before each."""
    import subprocess
    root = Path(__file__).resolve().parents[1]
    mods = sorted(".".join(p.relative_to(root).with_suffix("").parts).removesuffix(".__init__")
                  for p in (root / "ergoshort").rglob("*.py") if p.name != "__main__.py")
    code = ("import importlib, sys\nbad = []\nfor m in sys.argv[1:]:\n"
            "    for k in [k for k in sys.modules if k.split('.')[0] == 'ergoshort']:\n        del sys.modules[k]\n"
            "    try:\n        importlib.import_module(m)\n    except ImportError as e:\n        bad.append(f'{m}: {e}')\n"
            "print('\\n'.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code, *mods], cwd=root, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "", out.stdout + out.stderr[-2000:]
