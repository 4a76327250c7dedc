"""``python -m motorlib.matfix``: its options, its rules, and a line per file as it is done.

Each file's line is printed once the file is repaired (or has failed), so an interrupted
run (Ctrl-C) has already said what it wrote; it then says it was interrupted and exits
with status 130. The file in progress when the run stops is not replaced: an output is
moved into place only once complete and verified. A run stopped by SIGTERM (``kill``, a
job scheduler's time limit) ends the same way, with status 143, and so also removes the
temporary file of the one in progress (Python's default for SIGTERM would end at once
and leave it behind).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from ..termination import exit_status, stops_unwind
from . import one_line, repairs

_RULES = """\
what is never overwritten, whatever the flags:
  * a source: sources are only read (except with --in-place); no output is
    ever written onto a file of this run, also not through another name: a
    name differing only in case or Unicode form (as case-insensitive file
    systems see it), a hard link or a symbolic link;
  * a file that is not an earlier matfix output: --force replaces an existing
    output only when it is a regular file (not a link), is no source of this
    run, holds only names MATLAB can load and its header text says
    'motorlib.matfix output' (every v5/v7.3 file written with --out does; v4
    files have no header, so a v4 file is replaced only when it already holds
    exactly what is written now);
  * an earlier output with other data: --force first copies it to NAME.bak
    (one holding just what is written now is replaced without a copy);
  * a backup: --in-place keeps NAME.bak (NAME.1.bak, ... if taken), and no
    backup is ever replaced.
--in-place refuses symbolic links (repair the file they point to) and files
with several hard links (their other names would keep the old file).
Outputs keep their source's permissions. If another program writes an output
while matfix does, one of them wins and matfix reports the conflict.
Crafted files (deep nesting, decompression bombs, huge declared sizes) fail
with a reason; the batch goes on. Exit status: 0 if no file failed, 1 if one
did, 2 for bad arguments (e.g. an --out that cannot be created), 130 when
interrupted (Ctrl-C) and 143 when terminated (SIGTERM) after the files already
listed.
"""


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (1 if any file failed).

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from motorlib.matfile import write_mat_raw_names
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = write_mat_raw_names(folder / "2a weights A10.mat",
    ...                         {"2a weights A10_Value": np.zeros((5, 2))})
    >>> main([str(folder), "--out", str(folder / "fixed"), "--dry-run", "--no-progress"])
    would be fixed: '...2a weights A10.mat' -> '...x2aWeightsA10.mat' \
('2a weights A10_Value' -> 'x2aWeightsA10_Value')
    dry run: 1 fixed, 0 already fine, 0 failed
    0
    """
    parser = argparse.ArgumentParser(
        prog="python -m motorlib.matfix",
        description="Rename variables MATLAB cannot load (and give files safe names), "
        "verifying every output against its source. Sources are never modified, "
        "except with --in-place (which keeps a .bak copy).",
        epilog=_RULES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("paths", nargs="+", metavar="FILES_OR_FOLDERS")
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--out", metavar="DIR", help="write repaired copies into DIR")
    where.add_argument("--in-place", action="store_true",
                       help="replace each source after verifying; keep NAME.bak")
    parser.add_argument("--dry-run", action="store_true", help="list changes, write nothing")
    parser.add_argument("--force", action="store_true",
                        help="replace earlier outputs of matfix (nothing else; see below)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    results = []
    try:
        with stops_unwind():
            for r in repairs(args.paths, out=args.out, in_place=args.in_place,
                             dry_run=args.dry_run, force=args.force,
                             progress=False if args.no_progress else None):
                print(r.line(), flush=True)
                results.append(r)
    except ValueError as err:            # bad arguments: raised before any file is read
        parser.error(one_line(str(err)))
    except KeyboardInterrupt as stop:
        status = exit_status(stop)
        print(f"{'terminated' if status == 143 else 'interrupted'} after {len(results)} files "
              f"(listed above); the file in progress was not replaced")
        return status
    counts = {s: sum(r.status == s for r in results) for s in ("fixed", "already fine", "failed")}
    print(f"{'dry run: ' if args.dry_run else ''}{counts['fixed']} fixed, "
          f"{counts['already fine']} already fine, {counts['failed']} failed")
    return 1 if counts["failed"] else 0
