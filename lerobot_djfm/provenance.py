"""The versions of the packages a rollout's numbers depend on, recorded beside every benchmark result.

The same weights on the same reset seeds give different episodes under MuJoCo 4.0.1 and 4.2.0 (the pen
recipe: 1.2-4.8 points less success per N on 4.2.0; docs/results.md, "The physics engine"), so a result
means little without the simulator it ran on. The processor is recorded too: a pen cell archived on an Intel
Xeon repeats 13 of its first 20 episodes on an AMD EPYC, even with its own commit's code, weights and MuJoCo
("The physics engine"); the statistics stay comparable.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

# what the physics, the policy's arithmetic and the env wrappers come from
SIMULATION_STACK = ("mujoco", "gymnasium", "gymnasium-robotics", "torch", "numpy", "lerobot")
NOT_INSTALLED = "not installed"


def stack_versions(packages: tuple[str, ...] = SIMULATION_STACK) -> dict[str, str]:
    """{distribution: version} as this interpreter would import it (the first on sys.path wins)."""
    versions = {}
    for name in packages:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = NOT_INSTALLED
    return versions


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The processor's model name (/proc/cpuinfo's first "model name"; else what platform knows)."""
    try:
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def version_mismatch(recorded: dict[str, str] | None, current: dict[str, str]) -> list[str]:
    """'name recorded -> current' for each package whose version differs; none when nothing was recorded
    (results made before versions were kept)."""
    if not recorded:
        return []
    return [f"{name} {recorded[name]} -> {current.get(name, NOT_INSTALLED)}"
            for name in sorted(recorded) if recorded[name] != current.get(name, NOT_INSTALLED)]
