"""MkDocs hook: the committed results (tables, figures) become part of the site, so that the
guide links to the files themselves rather than to copies."""

from __future__ import annotations

from pathlib import Path

from mkdocs.structure.files import File, Files

RESULTS = Path(__file__).resolve().parent.parent / "results"
KINDS = {".md", ".csv", ".png", ".gif", ".json", ".tex", ".pdf", ".toml"}


def on_files(files: Files, config) -> Files:
    """Add every file of ``results/`` under ``results/`` of the site (Markdown tables as
    static files, not pages)."""
    for path in sorted(RESULTS.rglob("*")):
        if path.is_file() and path.suffix in KINDS:
            uri = "results/" + path.relative_to(RESULTS).as_posix()
            file = File.generated(config, uri, abs_src_path=str(path))
            if path.suffix == ".md":
                file.inclusion = file.inclusion.NOT_IN_NAV
            files.append(file)
    return files
