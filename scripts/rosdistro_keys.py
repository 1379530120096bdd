#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Write test/data/rosdistro_keys.txt from a ros/rosdistro checkout: the rosdep keys that resolve
on the ROS distribution's Ubuntu release (rosdep/base.yaml, rosdep/python.yaml) and the ROS
packages released in that distribution (<distro>/distribution.yaml), with the commit they came
from. test/test_rosdep_keys.py checks package.xml against the file, so a key rosdep cannot
resolve fails the tests instead of a user's `rosdep install`.

    python3 scripts/rosdistro_keys.py ROSDISTRO_CHECKOUT [--distro kilted] [--ubuntu noble]
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

import yaml

OUT = Path(__file__).resolve().parents[1] / "test" / "data" / "rosdistro_keys.txt"
INSTALLERS = {"apt", "pip", "source"}


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout


def resolves(rule: object, release: str) -> bool:
    """True if a rosdep rule's ``ubuntu`` entry gives something to install on ``release``."""
    if isinstance(rule, list):
        return bool(rule)
    if not isinstance(rule, dict):
        return False
    if INSTALLERS & rule.keys():   # {pip: {packages: [...]}} for every release
        return True
    for name in (release, "*"):
        if name in rule:
            return resolves(rule[name], release)
    return False


def rosdep_keys(repo: Path, release: str) -> list[str]:
    keys = set()
    for name in ("rosdep/base.yaml", "rosdep/python.yaml"):
        rules = yaml.safe_load(_git(repo, "show", f"HEAD:{name}"))
        keys |= {k for k, v in rules.items() if isinstance(v, dict)
                 and resolves(v.get("ubuntu"), release)}
    return sorted(keys)


def ros_packages(repo: Path, distro: str) -> list[str]:
    dist = yaml.safe_load(_git(repo, "show", f"HEAD:{distro}/distribution.yaml"))
    names = set()
    for repo_name, entry in dist["repositories"].items():
        release = entry.get("release")
        if release:   # a repository of one package may leave its package list out
            names |= set(release.get("packages", [repo_name]))
    return sorted(names)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rosdistro", type=Path, help="a git checkout of ros/rosdistro")
    ap.add_argument("--distro", default="kilted")
    ap.add_argument("--ubuntu", default="noble", help="the distro's Ubuntu release")
    a = ap.parse_args()
    commit = _git(a.rosdistro, "log", "-1", "--format=%H %cs").split()
    lines = [f"# ros/rosdistro commit {commit[0]} ({commit[1]}), written by "
             "scripts/rosdistro_keys.py",
             f"[rosdep {a.ubuntu}]  # rosdep/base.yaml + rosdep/python.yaml keys with an "
             f"ubuntu {a.ubuntu} rule",
             *rosdep_keys(a.rosdistro, a.ubuntu),
             f"[ros {a.distro}]  # packages released in {a.distro}/distribution.yaml",
             *ros_packages(a.rosdistro, a.distro)]
    OUT.write_text("\n".join(lines) + "\n")
    print(f"{OUT}: {len(lines) - 3} names")


if __name__ == "__main__":
    main()
