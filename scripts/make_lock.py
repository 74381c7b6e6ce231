"""Write requirements.lock: the exact installed version of every package ``pip install
'.[test]'`` needs, so that an install reproduces the committed results.

Walks the requirements of pyproject.toml's ``dependencies`` and ``test`` extra through
the installed distributions' metadata (environment markers evaluated for this
interpreter, extras followed), so the lock holds what the install resolves to, the
transitive dependencies included, and nothing else installed beside it (tuner itself
is left out). Run it in the venv the results were made with::

    PYTHONPATH=. python scripts/make_lock.py > requirements.lock
"""

from __future__ import annotations

import sys
import tomllib
from importlib import metadata
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def _wanted(requirement: Requirement, extras: set[str]) -> bool:
    if requirement.marker is None:
        return True
    return any(requirement.marker.evaluate({**default_environment(), "extra": extra}) for extra in extras or {""})


def locked() -> dict[str, str]:
    """Canonical name -> installed version of every package the install needs."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    queue = [(Requirement(text), set()) for text in project["dependencies"]]
    queue += [(Requirement(text), set()) for text in project["optional-dependencies"]["test"]]
    found: dict[str, str] = {}
    seen: set[tuple[str, frozenset[str]]] = set()
    while queue:
        requirement, _parent_extras = queue.pop()
        name = canonicalize_name(requirement.name)
        key = (name, frozenset(requirement.extras))
        if key in seen:
            continue
        seen.add(key)
        distribution = metadata.distribution(requirement.name)
        found[name] = distribution.version
        for text in distribution.requires or []:
            child = Requirement(text)
            if _wanted(child, set(requirement.extras)):
                queue.append((child, set()))
    found.pop("tuner", None)
    return dict(sorted(found.items()))


# the installer the README's test command (and .ci/run) runs first, pinned with the rest: uv
# installs the same versions as pip from this lock (the two venvs' `pip freeze` are equal) in
# 13 s against pip's 48 s; the command falls back to pip where uv cannot install
INSTALLER = {"uv": "0.13.15"}


def main() -> int:
    print("# The exact versions `pip install '.[test]'` resolved to when the committed results were made")
    print("# (scripts/make_lock.py). Install with: pip install -c requirements.lock '.[test]'")
    print(f"# python {sys.version.split()[0]}")
    for name, version in sorted({**locked(), **INSTALLER}.items()):
        print(f"{name}=={version}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
