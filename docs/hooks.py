"""MkDocs hook: put the committed pictures and videos the pages show into the site.

They stay where the repository keeps them (``reports/maps/*/map.png``, ``videos/``), so a page
links them by their repository path (``reports/maps/paper_example1/map.png``) exactly as the
README does, and the site always shows the committed files: nothing is copied into ``docs/``.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

ASSETS = ("reports/maps/*/map.png", "videos/*.png", "videos/*.mp4")
"""Repository files (glob patterns) the site serves under the same paths."""

UNIT = re.compile(r"\] \[(?=[^\]\n]*\](?!\())")
"""``[lo, hi] [m]`` in the generated tables: Python-Markdown would read it as a reference link."""


def on_files(files, config):
    repo = Path(config.config_file_path).parent
    for pattern in ASSETS:
        for path in sorted(repo.glob(pattern)):
            uri = path.relative_to(repo).as_posix()
            if files.get_file_from_path(uri) is None:
                files.append(
                    File(
                        uri,
                        src_dir=str(repo),
                        dest_dir=config.site_dir,
                        use_directory_urls=config.use_directory_urls,
                    )
                )
    return files


def on_page_markdown(markdown, page, config, files):
    return UNIT.sub("] &#91;", markdown)
