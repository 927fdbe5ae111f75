"""``python -m model.objects split`` rewrites split.json; ``... sheet [PATH]`` draws the test contact sheet."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args[:1] == ["split"]:
        from .split import write_split

        write_split()
        return 0
    if args[:1] == ["sheet"]:
        from .render import render_contact_sheet, sheet_ids

        render_contact_sheet(sheet_ids(), args[1] if len(args) > 1 else "docs/objects_test_split.png")
        return 0
    sys.stderr.write("usage: python -m model.objects split | sheet [PATH]\n")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
