"""exucobot-report SESSION.mcap: the metrics table, PNG plots and an HTML page of a session."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from exucobot_bridge.recording.errors import RecordingError
from exucobot_bridge.report.html_page import write_page
from exucobot_bridge.report.metrics import format_table, session_metrics
from exucobot_bridge.report.plots import all_figures
from exucobot_bridge.report.session_data import load_session


def write_report(session: Path, out: Path | None = None, allow_truncated: bool = False,
                 progress: bool | None = None) -> tuple[Path, dict[str, float]]:
    """Read `session`, write figures and index.html into `out` (default: next to it,
    <stem>_report/); return the page and the metrics."""
    data = load_session(session, allow_truncated=allow_truncated, progress=progress)
    metrics = session_metrics(data)
    out = out if out is not None else session.with_name(f"{session.stem}_report")
    figures = all_figures(data, out)
    return write_page(data, metrics, figures, out), metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="exucobot-report", description=__doc__)
    parser.add_argument("session", type=Path, help="an MCAP recorded by `recorder`")
    parser.add_argument("-o", "--out", type=Path, help="output directory "
                        "(default: <session>_report next to the file)")
    parser.add_argument("--allow-truncated", action="store_true",
                        help="use what is readable of a file the recorder did not finish")
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="always show a progress bar (default: on files of 50000+ messages)")
    bar.add_argument("--no-progress", dest="progress", action="store_false")
    args = parser.parse_args(argv)
    try:
        page, metrics = write_report(args.session, args.out, args.allow_truncated,
                                     args.progress)
    except RecordingError as exc:
        print(f"exucobot-report: {exc}", file=sys.stderr)
        return 1
    print(format_table(metrics))
    print(f"report: {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
