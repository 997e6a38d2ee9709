"""constraints.txt (the simulator stack `make setup` installs) agrees with pyproject.toml's ranges."""

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def pins() -> dict[str, str]:
    out = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            req = Requirement(line)
            (spec,) = req.specifier
            assert spec.operator == "==", f"constraints.txt must pin exact versions, got {line!r}"
            out[canonicalize_name(req.name)] = spec.version
    return out


def test_every_pin_is_inside_pyprojects_range():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    ranges = {canonicalize_name(r.name): r.specifier for r in map(Requirement, deps)}
    pinned = pins()
    assert {"mujoco", "gymnasium", "gymnasium-robotics", "torch", "numpy", "lerobot"} <= set(pinned)
    for name, version in pinned.items():
        if name in ranges:
            assert version in ranges[name], f"constraints.txt pins {name}=={version} outside pyproject's {ranges[name]}"


def test_mujocos_split_packages_are_pinned_together():
    # MuJoCo 4 ships as mujoco + mujoco-core + mujoco-studio; mixed versions fail at import
    pinned = pins()
    assert pinned["mujoco-core"] == pinned["mujoco-studio"] == pinned["mujoco"]
