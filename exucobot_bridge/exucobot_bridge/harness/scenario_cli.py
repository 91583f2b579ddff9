"""`exucobot-scenario`: run the whole loop in simulated time from the command line.

    exucobot-scenario [SCENARIO.yaml] [-s name=value ...] [-o run.mcap]

SCENARIO.yaml holds Scenario fields (harness/scenario.py: `Scenario.from_mapping`); `-s`
overrides or adds top-level ones, values parsed as YAML (`-s model=mass_spring_damper -s
'links={reference: thesis}' -s seed=3`). It prints what the run measured — delay of the robot
behind the model's UIP, RMS after that delay, the loop's counters, a robot fault by name — and
with `-o` writes the MCAP the recorder would have written, for `exucobot-report`. Exit 0 when
the run had no robot fault, 1 with one, 2 when the scenario is invalid (named).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from exucobot_bridge.analysis.tracking import crossing_delays_s, rms_after_delay_m
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import SystemRun, run


def parse(argv: list[str] | None) -> tuple[Scenario, Path | None]:
    parser = argparse.ArgumentParser(prog="exucobot-scenario", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?", type=Path, help="a YAML file of Scenario fields")
    parser.add_argument("-s", "--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a top-level Scenario field (value in YAML syntax)")
    parser.add_argument("-o", "--output", type=Path, help="write the run as MCAP here")
    args = parser.parse_args(argv)
    values: dict[str, Any] = {}
    if args.scenario is not None:
        try:
            loaded = yaml.safe_load(args.scenario.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"scenario file {str(args.scenario)!r}: {exc}") from exc
        if not isinstance(loaded, dict):
            raise ConfigError(f"scenario file {str(args.scenario)!r} must hold a mapping")
        values.update(loaded)
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ConfigError(f"-s {item!r} must be NAME=VALUE")
        values[name.strip()] = yaml.safe_load(text)
    return Scenario.from_mapping(values), args.output


def summary(r: SystemRun) -> dict[str, float | int | str]:
    """Delay (ms, by level crossings on x) and RMS (mm) of the EE behind the sent UIP."""
    out: dict[str, float | int | str] = {"simulated_s": float(r.t_s[-1] + 1e-3),
                                         "wall_s": round(r.wall_s, 2)}
    out["faster_than_real_time"] = round(out["simulated_s"] / max(r.wall_s, 1e-9), 2)  # type: ignore[operator]
    sent = r.sample_position_base_m[:, 0] if len(r.sample_sent_s) > 1 else np.zeros(0)
    swing = float(np.abs(sent - sent[0]).max()) if len(sent) else 0.0
    if swing > 1e-3:
        levels = sent[0] + np.linspace(-0.5, 0.5, 11) * swing
        delays = crossing_delays_s(r.sample_sent_s, sent, r.t_s, r.measured_base_m[:, 0], levels)
        if len(delays):
            delay = float(np.median(delays))
            after = r.t_s > r.model_start_s
            out["ee_delay_ms"] = round(delay * 1e3, 2)
            out["ee_rms_mm"] = round(1e3 * rms_after_delay_m(
                r.sample_sent_s, sent, r.t_s[after], r.measured_base_m[after, 0], delay), 4)
    out["swing_x_mm"] = round(swing * 1e3, 2)
    out.update(r.counters)
    out["fault"] = r.fault or "none"
    return out


def main(argv: list[str] | None = None) -> int:
    try:
        scenario, output = parse(argv)
    except ConfigError as exc:
        print(f"exucobot-scenario: refusing to run: {exc}", file=sys.stderr)
        return 2
    result = run(scenario, keep_messages=output is not None)
    for key, value in summary(result).items():
        print(f"{key:>24}: {value}")
    if output is not None:
        from exucobot_bridge.harness.run_recording import write_mcap
        print(f"{write_mcap(result, output)} messages written to {output}")
    return 1 if result.fault else 0


if __name__ == "__main__":
    raise SystemExit(main())
