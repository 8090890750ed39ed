"""`cdpm execute PLAN.mcap`"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import click

from ..rig import defaults as rig_defaults
from ..rig.targets import TARGETS


def _parse_faults(specs: tuple[str, ...]) -> dict:
    """``PLC:FIELD=VALUE`` (repeatable) -> {plc: PlcFaults}; for tests and demonstrations of the emulated rig."""
    from ..errors import InputError
    from ..rig.emulator import PlcFaults

    kinds = {f.name: f for f in dataclasses.fields(PlcFaults)}
    out: dict = {}
    for spec in specs:
        plc, _, assignment = spec.partition(":")
        name, _, value = assignment.partition("=")
        if not plc or name not in kinds or not value:
            raise InputError(f"--sim-fault {spec!r}: expected PLC:FIELD=VALUE with FIELD one of {', '.join(kinds)}")
        try:
            parsed = int(value) if kinds[name].type in ("int", "int | None") else float(value)
        except ValueError:
            raise InputError(f"--sim-fault {spec!r}: {value!r} is not a number") from None
        out[plc] = dataclasses.replace(out.get(plc, PlcFaults()), **{name: parsed})
    return out


@click.command()
@click.argument("plan_file", metavar="PLAN.mcap", type=click.Path())
@click.option("--robot", "robot_file", type=click.Path(dir_okay=False), default=None,
              help="Robot file [default: the one attached to the plan]. Must be the plan's robot; may differ in "
                   "the PLCs' host/port/rack/slot/db only.")
@click.option("--target", type=click.Choice(TARGETS.names()), default="sim", show_default=True,
              help="; ".join(f"{name}: {t.help}" for name, t in TARGETS.items()) + ".")
@click.option("-o", "--log", "log_file", type=click.Path(dir_okay=False), default=None,
              help="Execution log [default: execute-<UTC time>.mcap beside the plan, a new one per run]. A run that "
                   "moved nothing is written as <name>-nothing-moved.mcap instead and replaces no log.")
@click.option("--buffer-s", type=float, default=None,
              help=f"Setpoints kept ahead in every PLC's ring, s [default: {rig_defaults.BUFFER_S:g}, at least 4 "
                   "samples].")
@click.option("--watchdog-ms", type=click.IntRange(30, 65535), default=rig_defaults.WATCHDOG_MS, show_default=True,
              help="The PLCs hold when the PC's heartbeat stops this long; the PC waits as long for a silent PLC.")
@click.option("--slack-fraction", type=click.FloatRange(0.0, 1.0), default=None,
              help="SLACK: a load cell below this fraction of the planned tension (or below --slack-floor) for "
                   "5 samples stops the run [default: 0.5]. With --target sim the emulated PLCs use it too.")
@click.option("--slack-floor", "slack_floor_N", type=click.FloatRange(0.0), default=None,
              help="SLACK floor, N: a load cell below it counts as slack whatever the plan [default: 1].")
@click.option("--sim-fault", "sim_faults", multiple=True, hidden=True,
              help="Inject a fault into an emulated PLC: PLC:FIELD=VALUE (emulator.PlcFaults).")
@click.option("--planned-loadcell", is_flag=True, hidden=True,
              help="Emulated load cells read the planned tensions instead of the truth simulator's.")
@click.option("--sim-truth", "truth_file", type=click.Path(dir_okay=False), default=None, hidden=True,
              help="The emulated rig's load cells read the truth simulator of this robot file (same cables; other "
                   "anchors, length offsets, cable) instead of the plan's: a rig that is not its file, for "
                   "calibration tests and demos.")
@click.option("--virtual-time", is_flag=True, hidden=True,
              help="Run the streamer and the emulated rig on virtual time (rig.clock.SteppedClock): timing that "
                   "does not depend on the machine's load, for tests.")
def execute(plan_file: str, robot_file: str | None, target: str, log_file: str | None, buffer_s: float | None,
            watchdog_ms: int, slack_fraction: float | None, slack_floor_N: float | None, sim_faults: tuple[str, ...],
            planned_loadcell: bool, truth_file: str | None, virtual_time: bool) -> None:
    """Stream PLAN.mcap to the winch PLCs (or to an emulated rig) and log planned and measured values.

    Exit status 2 for an unusable plan or robot file or a setpoint beyond a winch's limits (nothing moved),
    4 for a rig fault or Ctrl-C (every PLC told to hold; the log is complete).
    """
    from ..errors import InputError, RigError, located
    from ..io.mcap_log import read_plan_mcap
    from ..rig import fromplan
    from ..rig.run import SimOptions, execute as run_execute
    from ..rig.stream import StreamOptions

    from ..rig.logname import default_log_path

    log_path = Path(log_file) if log_file else default_log_path(Path(plan_file).parent)
    try:
        plan = read_plan_mcap(plan_file)
        robot = fromplan.robot_for_plan(plan, robot_file)
        with located(file=str(plan_file)):
            sp = fromplan.setpoints_from_plan(plan, robot)
        defaults = StreamOptions()
        lookahead = fromplan.choose_buffer_s(sp.rate_hz, defaults.cycle_s, buffer_s)
        options = dataclasses.replace(defaults, lookahead_s=lookahead, watchdog_ms=watchdog_ms,
                                      plc_timeout_s=watchdog_ms * 1e-3)
        slack = {k: v for k, v in (("slack_fraction", slack_fraction), ("slack_floor_N", slack_floor_N))
                 if v is not None}
        options = dataclasses.replace(options, **slack)
        faults = _parse_faults(sim_faults)
        if (faults or virtual_time or truth_file) and target != "sim":
            raise InputError("--sim-fault, --sim-truth and --virtual-time need --target sim: they act on the "
                             "emulated rig")
        if truth_file and planned_loadcell:
            raise InputError("--sim-truth and --planned-loadcell exclude each other")
        from ..rig.emulator import PlcProgramOptions

        sim = SimOptions(ring_slots=fromplan.ring_slots_for(lookahead, sp.rate_hz), faults=faults,
                         program=PlcProgramOptions(**slack))     # the emulated PLCs' own SLACK constants
        if target == "sim" and not planned_loadcell:
            from ..rig.loadcell import TruthLoadCell

            truth, truth_length = robot, plan.length_m
            if truth_file:
                truth, truth_length = _truth_robot(truth_file, robot, sp.length_m)
            sim = dataclasses.replace(sim, loadcell=TruthLoadCell(truth, plan.pose, truth_length,
                                                                  noise_N=sim.noise_N, seed=sim.seed))
        try:
            from ..rig.clock import SteppedClock

            clock = SteppedClock() if virtual_time else None
            if virtual_time:
                sim = dataclasses.replace(sim, processes=False)   # virtual time needs the PLCs in this process
            line = StatusLine() if sys.stderr.isatty() else None          # a live line on a terminal only
            try:
                res = run_execute(robot, sp, target, log_path, options=options, sim=sim, clock=clock,
                                  status=line)
            finally:
                if line is not None:
                    line.end()
        except RigError as err:
            written = getattr(err, "log_path", str(log_path))
            raise RigError(f"{err}; log {written}", **err.where) from None
    except KeyboardInterrupt:
        raise RigError("execution aborted by Ctrl-C before streaming; nothing moved") from None
    from ..rig.log import read_execution_log

    from ..rig.cycles import log_cycle_stats

    log = read_execution_log(res.log_path)
    stats = fromplan.tracking_stats(log)
    click.echo(format_summary(plan_file, target, res, lookahead, sp.rate_hz, robot.cable_names, stats,
                              log_cycle_stats(log)))


def _truth_robot(path: str, robot, commanded_m):
    """(the robot file ``path`` as the emulated rig's truth, its unstrained lengths for the commanded ones)."""
    from ..description import load_robot
    from ..errors import InputError

    truth = load_robot(path)
    if truth.cable_names != robot.cable_names:
        raise InputError(f"{path}: its cables ({', '.join(truth.cable_names)}) are not the plan's "
                         f"({', '.join(robot.cable_names)})", file=path)
    return truth, commanded_m + truth.length_offset_m[None, :]


def format_status(f: dict) -> str:
    """One status line from Streamer.live's figures."""
    t = "-" if f["t_s"] is None else f"{f['t_s']:.2f}"
    return (f"sample {max(f['sample'], 0)}/{f['samples']}  t {t}/{f['duration_s']:.2f} s  buffer "
            f"{f['buffer_s'] * 1e3:.0f} ms  worst dev {f['length_dev_mm']:.2f} mm {f['tension_dev_N']:.1f} N  "
            f"latency {f['latency_s'] * 1e3:.1f} ms")


class StatusLine:
    """Rewrites one line of stderr (a terminal) with the run's live figures; ``end()`` clears it."""

    def __init__(self) -> None:
        self._width = 0

    def __call__(self, figures: dict) -> None:
        text = format_status(figures)
        sys.stderr.write("\r" + text.ljust(self._width))
        sys.stderr.flush()
        self._width = len(text)

    def end(self) -> None:
        if self._width:
            sys.stderr.write("\r" + " " * self._width + "\r")
            sys.stderr.flush()


def format_summary(plan_file: str, target: str, res, buffer_s: float, rate_hz: float, cables: tuple[str, ...],
                   stats: dict, cycles=None) -> str:
    """One screen: what ran, how well it kept time, how well the winches and load cells followed the plan.
    ``cycles``: the log's cdpm_plan.rig.cycles.CycleStats (the report shows the same; default: res's figures)."""
    ms = 1e3
    cyc = cycles if cycles is not None else res
    executing = f" ({cycles.executing} with every PLC executing)" if cycles is not None else ""
    lines = [f"executed {plan_file} on {target}: {res.samples} samples at {rate_hz:g} Hz in {res.duration_s:.2f} s, "
             f"{cyc.cycles} PC cycles{executing}, buffer {buffer_s:g} s",
             f"underruns {res.underruns}; cycle latency p50 {cyc.latency_p50_s * ms:.2f} ms, "
             f"p99 {cyc.latency_p99_s * ms:.2f} ms, max {cyc.latency_max_s * ms:.2f} ms"
             + ("" if res.min_buffer_s is None else f"; least buffer left {res.min_buffer_s * ms:.0f} ms"),
             f"{'cable':<8}{'max tracking err mm':>20}{'max load-cell dev N':>21}"]
    for name, e, d in zip(cables, stats["tracking_m"], stats["load_dev_N"]):
        lines.append(f"{name:<8}{e * 1e3:>20.3f}{d:>21.2f}")
    lines.append(f"wrote {res.log_path}")
    return "\n".join(lines)
