"""Check a virtual environment against a lock file of pinned requirements.

    python tools/lock-check.py LOCK [EXTRA...]

run with the environment's Python. Fails (status 1, one line per problem)
when

* a package is installed that the lock does not pin for this interpreter and
  platform, or at another version than the lock's (something other than the
  lock was installed: the build of omnictrl, a tool pulled a package);
* a package the lock pins for this interpreter is missing;
* a requirement of pyproject.toml (the dependencies and the given extras) is
  not met by the lock's version (the lock is stale: run `make lock`).

pip, setuptools and wheel (the virtual environment's own installer) and
omnictrl itself are not part of the lock.
"""

from __future__ import annotations

import re
import sys
from importlib import metadata
from pathlib import Path

from packaging.markers import Marker
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

try:
    import tomllib  # novermin: tomli below on Python 3.10
except ImportError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
NOT_LOCKED = {"pip", "setuptools", "wheel", "omnictrl"}
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?$")


def locked(path: Path) -> dict[str, Version]:
    """The lock's pins that apply to this interpreter and platform."""
    pins: dict[str, Version] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = _PIN.match(line)
        if m is None:
            continue
        name, version, marker = m.groups()
        if marker is None or Marker(marker).evaluate():
            pins[canonicalize_name(name)] = Version(version)
    return pins


def installed() -> dict[str, Version]:
    """Every distribution installed in this environment."""
    found: dict[str, Version] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            found[canonicalize_name(name)] = Version(dist.version)
    return found


def required(extras: list[str]) -> list[Requirement]:
    """pyproject.toml's requirements that apply here, with the given extras."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for extra in extras:
        reqs += [Requirement(r) for r in project["optional-dependencies"][extra]]
    return [r for r in reqs if r.marker is None or r.marker.evaluate({"extra": ""})]


def problems(lock: Path, extras: list[str]) -> list[str]:
    pins, have = locked(lock), installed()
    out = []
    for name, version in sorted(have.items()):
        if name in NOT_LOCKED:
            continue
        if name not in pins:
            out.append(f"{name} {version} is installed but not in {lock.name}")
        elif pins[name] != version:
            out.append(f"{name} {version} is installed, {lock.name} pins {pins[name]}")
    for name, version in sorted(pins.items()):
        if name not in have:
            out.append(f"{name} {version} is pinned by {lock.name} but not installed")
    for req in required(extras):
        name = canonicalize_name(req.name)
        if name not in pins:
            out.append(f"pyproject.toml requires {req}, which {lock.name} lacks")
        elif not req.specifier.contains(pins[name], prereleases=True):
            out.append(f"pyproject.toml requires {req}, {lock.name} pins {pins[name]}")
    return out


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    lock = Path(argv[0])
    found = problems(lock, argv[1:])
    for line in found:
        print(f"lock-check: {line}", file=sys.stderr)
    if found:
        print(f"lock-check: this environment is not {lock}: see make lock", file=sys.stderr)
        return 1
    print(f"lock-check: the environment is {lock}, {len(locked(lock))} packages")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
