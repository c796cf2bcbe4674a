"""Fetch the corpus of real drawings (drawings.json) into $ERGOSHORT_DRAWINGS or
../shared/drawings, each at the commit it was taken from. The files stay out of git: most of
their repositories state no licence.

    python tests/corpus/fetch.py [--force]
"""
from __future__ import annotations

import argparse
import json
import sys
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from ergoshort.core.paths import drawings_folder  # noqa: E402

MANIFEST = Path(__file__).with_name("drawings.json")
RAW = "https://raw.githubusercontent.com/{repo}/{commit}/{path}"


def main() -> int:
    p = argparse.ArgumentParser(description="fetch the real drawings the corpus test reads")
    p.add_argument("--force", action="store_true", help="fetch again files that are already there")
    a = p.parse_args()
    folder = drawings_folder()
    folder.mkdir(parents=True, exist_ok=True)
    done = set()
    for e in json.loads(MANIFEST.read_text(encoding="utf-8"))["drawings"]:
        target = folder / e["file"]
        if e["file"] in done or (target.exists() and not a.force):
            continue
        url = RAW.format(**e["source"])
        try:
            with urllib.request.urlopen(url, timeout=60) as r:
                target.write_bytes(r.read())
        except OSError as err:
            print(f"error: {url}: {err}", file=sys.stderr)
            return 1
        done.add(e["file"])
        print(f"fetched {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
