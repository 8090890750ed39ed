"""`cdpm emulate ROBOT.yaml [--plan PLAN.mcap] [--ports ...]`"""
from __future__ import annotations

import click


@click.command()
@click.argument("robot_file", metavar="ROBOT.yaml", type=click.Path(dir_okay=False))
@click.option("--plan", "plan_file", type=click.Path(dir_okay=False), default=None,
              help="Stand the winches at this plan's first lengths and read its truth-simulator load cells "
                   "[default: straight-line lengths at the frame's centre, load cells at tension_min].")
@click.option("--ports", default=None,
              help="TCP ports on 127.0.0.1, one per PLC in the robot file's order, comma-separated; 0 = a free port "
                   "[default: the robot file's s7 port of a PLC on 127.0.0.1 or localhost, else a free port].")
def emulate(robot_file: str, plan_file: str | None, ports: str | None) -> None:
    """Run the robot's PLCs, emulated, each in its own process on 127.0.0.1, until Ctrl-C or SIGTERM.

    Prints one line per PLC (`NAME 127.0.0.1:PORT DB10`) once all serve; `cdpm execute --target plc` with a robot
    file pointing at these endpoints, an HMI or any S7 client can then talk to them. Exit status 2 for a bad file or
    option, 4 if a PLC cannot start (e.g. its port is taken).
    """
    import numpy as np

    from ..description import load_robot
    from ..errors import InputError
    from ..rig.emulator import ConstantLoadCell, PlcProgramOptions, s7_settings
    from ..rig.procs import RigSpec, serve
    from ..rig.targets import wired_plcs

    robot = load_robot(robot_file)
    names = [p.name for p in wired_plcs(robot)]
    chosen = _ports(robot, ports)
    if plan_file is not None:
        from ..io.mcap_log import read_plan_mcap
        from ..rig.fromplan import robot_for_plan
        from ..rig.loadcell import TruthLoadCell

        plan = read_plan_mcap(plan_file)
        robot = robot_for_plan(plan, robot_file)
        from ..result import commanded_length

        initial = commanded_length(robot, plan.length_m[:1])[0]    # the axes hold commanded lengths
        loadcell = TruthLoadCell(robot, plan.pose, plan.length_m)
    else:
        centre = 0.5 * (np.asarray(robot.frame_min_m) + np.asarray(robot.frame_max_m))
        initial = np.linalg.norm(robot.anchor_world_m - (centre + robot.attach_platform_m), axis=1)
        loadcell = ConstantLoadCell(robot.tension_min_N)
    if not names:
        raise InputError(f"{robot_file}: no PLC drives a winch: nothing to emulate", key="plcs")
    spec = RigSpec(robot, initial, loadcell, ports=chosen, program=PlcProgramOptions())

    def ready(served: dict[str, int]) -> None:
        for p in robot.plcs:
            if p.name in served:
                click.echo(f"{p.name} 127.0.0.1:{served[p.name]} DB{s7_settings(p).db}")
        click.echo(f"emulating {len(served)} PLCs; Ctrl-C or SIGTERM stops them", err=True)

    serve(spec, ready)
    click.echo("stopped", err=True)


def _ports(robot, spec: str | None) -> dict[str, int]:
    from ..errors import InputError
    from ..rig.emulator import s7_settings

    if spec is None:
        local = ("127.0.0.1", "localhost")
        return {p.name: (s7_settings(p).port if s7_settings(p).host in local else 0) for p in robot.plcs}
    parts = [x.strip() for x in spec.split(",")]
    if len(parts) != len(robot.plcs) or not all(x.isdigit() and int(x) <= 65535 for x in parts):
        raise InputError(f"ports {spec!r}: give {len(robot.plcs)} TCP port numbers (0-65535), one per PLC "
                         f"({', '.join(p.name for p in robot.plcs)})", key="ports")
    return {p.name: int(x) for p, x in zip(robot.plcs, parts)}
