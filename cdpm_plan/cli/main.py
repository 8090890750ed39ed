"""The `cdpm` group. Subcommands live in their own modules and are imported only when invoked,
so that `cdpm --help` stays fast. This is the one place where a CdpmError becomes an exit status."""
from __future__ import annotations

import importlib
import re
import sys
from typing import NoReturn

import click

# name -> (module, attribute, one-line help). Keep the help here so that `cdpm --help` imports nothing.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "validate": ("cdpm_plan.cli.validate", "validate", "Check robot and trajectory files."),
    "cable": ("cdpm_plan.cli.cable", "cable", "Size one sagging cable, or a CSV batch of cables."),
    "plan": ("cdpm_plan.cli.plan", "plan", "Plan a trajectory: tensions, cable lengths, winch setpoints."),
    "report": ("cdpm_plan.cli.report", "report", "Write an HTML report with figures of a plan folder."),
    "execute": ("cdpm_plan.cli.execute", "execute", "Stream a plan to the winch PLCs or to an emulated rig."),
    "emulate": ("cdpm_plan.cli.emulate", "emulate", "Run a robot's PLCs, emulated, on 127.0.0.1 until Ctrl-C."),
    "calibrate": ("cdpm_plan.cli.calibrate", "calibrate", "Identify a rig's anchors, offsets, density, EA from measurements."),
    "calibration-poses": ("cdpm_plan.cli.calibration_poses", "calibration_poses", "Choose D-optimal static poses to measure for a calibration."),
    "workspace": ("cdpm_plan.cli.workspace", "workspace", "Map where the robot can hold its platform: margins, stiffness."),
}


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        module, attr, _ = COMMANDS[name]
        return getattr(importlib.import_module(module), attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][2]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


def _fmt_value(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt_value(x) for x in v)
    return str(v)


def format_problem(message: str, where: dict, option_of: dict[str, str] | None = None) -> str:
    """One problem as the line the user sees: the message, prefixed with the file (and line, column) and followed
    by the sample, time, pose and cables, each only if the message does not already say it. The parameter named by
    ``where["key"]`` is shown as its CLI flag when the command has one (``option_of``: parameter -> flag)."""
    key = where.get("key")
    flag = (option_of or {}).get(key) if isinstance(key, str) else None
    if flag:
        message = re.sub(rf"(?<![\w.\[-]){re.escape(key)}(?![\w\[])", flag, message)
    file = where.get("file")
    if file is not None and str(file) not in message:
        loc = ":".join([str(file)] + [str(where[k]) for k in ("line", "column") if where.get(k) is not None])
        tail = f" {key}" if isinstance(key, str) and key and key not in message and not flag else ""
        message = f"{loc}:{tail} {message}"
    extra = []
    if where.get("sample") is not None and "sample" not in message:
        extra.append(f"sample {where['sample']}")
    if where.get("t_s") is not None and "t = " not in message:
        extra.append(f"t = {_fmt_value(where['t_s'])} s")
    if where.get("pose") is not None and "pose" not in message:
        extra.append(f"pose [{_fmt_value(where['pose'])}]")
    for k, label in (("cables", "cables"), ("cable", "cable"), ("plc", "PLC")):
        v = where.get(k)
        if v is not None and v != [] and _fmt_value(v) not in message:
            extra.append(f"{label} {_fmt_value(v)}")
    return f"{message} ({'; '.join(extra)})" if extra else message


def format_error(err: Exception, option_of: dict[str, str] | None = None) -> list[str]:
    """The lines printed for an error: one per problem, each formatted by ``format_problem``."""
    details = getattr(err, "details", None)
    if not details:
        return [str(err).splitlines()[0] if str(err) else type(err).__name__]
    return [format_problem(p.message, p.where, option_of) for p in details]


def fail(err: Exception, option_of: dict[str, str] | None = None) -> NoReturn:
    """Print a CdpmError's lines to stderr and exit with its status."""
    for line in format_error(err, option_of):
        click.echo(f"error: {line}", err=True)
    sys.exit(getattr(err, "exit_code", 1))


def _option_flags(ctx: click.Context) -> dict[str, str]:
    """Parameter name -> its long flag, for the subcommand being run (``rate_hz`` -> ``--rate``)."""
    name = ctx.invoked_subcommand
    sub = ctx.command.get_command(ctx, name) if name else None
    return {p.name: max(p.opts, key=len) for p in getattr(sub, "params", ()) if isinstance(p, click.Option)}


class CdpmGroup(LazyGroup):
    def invoke(self, ctx: click.Context):
        from ..errors import CdpmError
        from .signals import Interrupted, handled

        try:
            with handled():
                return super().invoke(ctx)
        except CdpmError as err:
            fail(err, _option_flags(ctx))
        except KeyboardInterrupt as err:      # SIGINT, SIGTERM, SIGHUP (cli/signals.py): one line, 128 + signal
            code = err.exit_code if isinstance(err, Interrupted) else 130
            click.echo(f"error: interrupted by {err.args[0] if isinstance(err, Interrupted) else 'SIGINT'}", err=True)
            sys.exit(code)
        except RecursionError:
            # pathological nesting that a parser did not bound: one line rather than a traceback
            click.echo("error: input nested too deeply", err=True)
            sys.exit(2)
        except MemoryError:
            click.echo("error: out of memory (input too large)", err=True)
            sys.exit(2)


@click.group(cls=CdpmGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="cdpm", prog_name="cdpm")
def cli() -> None:
    """Plan, execute and report motions of cable-driven parallel robots with sagging cables.

    Exit status: 0 success, 2 invalid input, 3 infeasible plan, 4 rig fault or aborted execution; 130, 143, 129
    interrupted by SIGINT (Ctrl-C), SIGTERM or SIGHUP (128 + the signal; execute: 4).
    """


def main() -> None:
    cli(prog_name="cdpm")
