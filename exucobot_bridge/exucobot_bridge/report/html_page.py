"""The report's HTML page: the metrics table and the figures, one self-contained directory."""

from __future__ import annotations

import html
import time
from pathlib import Path

from exucobot_bridge.report.metrics import UNITS
from exucobot_bridge.report.session_data import SessionData


def write_page(data: SessionData, metrics: dict[str, float], figures: list[Path],
               out: Path) -> Path:
    rows = "\n".join(f"<tr><td>{html.escape(k)}</td><td>{v:.3f}</td>"
                     f"<td>{html.escape(UNITS.get(k, ''))}</td></tr>" for k, v in metrics.items())
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in data.notes)
    images = "\n".join(f'<figure><img src="{p.name}" alt="{p.stem}"><figcaption>{p.stem}'
                       "</figcaption></figure>" for p in figures)
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>exuCobot session report</title>
<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse}}
td{{border:1px solid #ccc;padding:2px 8px}}img{{max-width:100%}}</style></head><body>
<h1>exuCobot session report</h1>
<p>Recording: <code>{html.escape(data.source)}</code><br>
Generated {time.strftime('%Y-%m-%d %H:%M:%S %Z')}</p>
{f'<h2>Notes</h2><ul>{notes}</ul>' if notes else ''}
<h2>Metrics</h2>
<table><tr><th>metric</th><th>value</th><th>unit</th></tr>
{rows}
</table>
<h2>Figures</h2>
{images}
</body></html>
"""
    path = out / "index.html"
    path.write_text(page)
    return path
