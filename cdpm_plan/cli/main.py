"""The `cdpm` group. Subcommands live in their own modules and are imported only when invoked,
so that `cdpm --help` stays fast. This is the one place where a CdpmError becomes an exit status."""
from __future__ import annotations

import importlib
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


def fail(err: Exception) -> NoReturn:
    """Print a CdpmError's lines to stderr and exit with its status."""
    for line in str(err).splitlines() or [type(err).__name__]:
        click.echo(f"error: {line}", err=True)
    sys.exit(getattr(err, "exit_code", 1))


class CdpmGroup(LazyGroup):
    def invoke(self, ctx: click.Context):
        from ..errors import CdpmError
        from .signals import Interrupted, handled

        try:
            with handled():
                return super().invoke(ctx)
        except CdpmError as err:
            fail(err)
        except KeyboardInterrupt as err:      # SIGINT, SIGTERM, SIGHUP (cli/signals.py): one line, 128 + signal
            code = err.exit_code if isinstance(err, Interrupted) else 130
            click.echo(f"error: interrupted by {err.args[0] if isinstance(err, Interrupted) else 'SIGINT'}", err=True)
            sys.exit(code)


@click.group(cls=CdpmGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="cdpm", prog_name="cdpm")
def cli() -> None:
    """Plan, execute and report motions of cable-driven parallel robots with sagging cables.

    Exit status: 0 success, 2 invalid input, 3 infeasible plan, 4 rig fault or aborted execution; 130, 143, 129
    interrupted by SIGINT (Ctrl-C), SIGTERM or SIGHUP (128 + the signal; execute: 4).
    """


def main() -> None:
    cli(prog_name="cdpm")
