"""The guide says what the code does: its options reference lists every option with the
code's default, and every "model §N" in the code names a section of docs/model.md."""

from __future__ import annotations

import inspect
import re
import subprocess
from dataclasses import fields
from pathlib import Path

from solvers import hybrid, ipopt, peers, pso

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def reference(heading: str) -> dict[str, str]:
    """The options table under ``### heading`` in docs/solvers.md: name -> default as written."""
    text = (DOCS / "solvers.md").read_text().split(f"### {heading}\n", 1)[1].split("\n### ")[0]
    return dict(re.findall(r"^\| `(\w+)` \| `([^`]*)` \|", text, re.M))


def test_options_reference_is_the_code():
    for heading, defaults in (("`ConstrainedPSO`", pso.DEFAULTS), ("`Ipopt`", ipopt.DEFAULTS),
                              ("Peers (`solvers.peers`)",
                               {f.name: f.default for f in fields(peers.PyswarmsOptions)})):
        documented = reference(heading)
        assert list(documented) == list(defaults), heading
        for name, value in defaults.items():
            written = f'"{value}"' if isinstance(value, str) else repr(value)
            assert documented[name] == written, name
    hybrid_options = [p for p in inspect.signature(hybrid.Hybrid).parameters]
    assert list(reference("`Hybrid`")) == hybrid_options


def test_every_model_section_cited_in_the_code_exists():
    sections = set(re.findall(r"^## (\d+)\. ", (DOCS / "model.md").read_text(), re.M))
    files = subprocess.run(["git", "ls-files", "*.py", "*.toml"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    cited = {n for f in files for n in re.findall(r"model §(\d+)", (ROOT / f).read_text())}
    assert cited and cited <= sections, cited - sections
    outside = "SPEC" + " §"  # spelled apart so that this file does not cite it
    assert not [f for f in files if outside in (ROOT / f).read_text()]
