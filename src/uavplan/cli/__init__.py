"""The `uavplan` command line: a thin layer over the Python API.

Exit codes: 0 success, 2 bad input (file, flag or scenario; one line on stderr), 3 no feasible
path found, 1 only for a bug.
"""

from __future__ import annotations

import sys

import click

from ..errors import UserError
from ..version import __version__
from .compare import compare_cmd
from .fleet import fleet_cmd
from .info import algorithms_cmd, evaluate_cmd, info_cmd, scenarios_cmd
from .plan import export_cmd, plan_cmd
from .reference import reference_cmd
from .replan import replan_cmd
from .report import report_cmd

#: The commands that may run the compiled (numba) kernels.
KERNEL_COMMANDS = ("info", "evaluate", "plan", "export", "compare", "reference", "report")
#: The line a command prints on stderr when it compiles the kernels (numba caches them).
COMPILING = "uavplan: compiling the zone kernels, once after install (30-60 s) ..."


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="uavplan")
@click.pass_context
def cli(ctx: click.Context) -> None:
    """UAV path planning with BA, DEBA and CPFIBA (Lin et al. 2019) and beyond."""
    if ctx.invoked_subcommand in KERNEL_COMMANDS:
        announce_compilation()


def announce_compilation() -> None:
    """Say once, on stderr, when numba starts compiling one of uavplan's kernels (a cache
    miss: the first run after install or after a kernel changed); cached loads say nothing."""
    from numba.core import event

    class Notice(event.Listener):
        """Prints COMPILING at the first compilation of a uavplan kernel."""

        said = False

        def on_start(self, ev: event.Event) -> None:
            """The first uavplan kernel compiling: one line."""
            func = getattr(ev.data.get("dispatcher"), "py_func", None)
            if not self.said and getattr(func, "__module__", "").startswith("uavplan."):
                Notice.said = True
                click.echo(COMPILING, err=True)

        def on_end(self, ev: event.Event) -> None:
            """Nothing to do when it ends."""

    event.register("numba:compile", Notice())


for command in (scenarios_cmd, algorithms_cmd, info_cmd, evaluate_cmd, plan_cmd, export_cmd,
                compare_cmd, reference_cmd, report_cmd, replan_cmd, fleet_cmd):
    cli.add_command(command)


def one_line(message: str) -> str:
    """A message on one line whatever it quotes (a file name or value with line breaks)."""
    return " ".join(message.split("\n")).replace("\r", " ")


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI, mapping bad input to exit 2 with one line on stderr."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")  # small products: one BLAS thread is fastest
    try:
        cli.main(args=argv, prog_name="uavplan", standalone_mode=False)
    except UserError as exc:
        click.echo(f"uavplan: error: {one_line(str(exc))}", err=True)
        raise SystemExit(2) from None
    except click.exceptions.UsageError as exc:
        where = f" {exc.ctx.command_path.split(' ', 1)[-1]}" if exc.ctx and exc.ctx.parent else ""
        click.echo(f"uavplan{where}: error: {one_line(exc.format_message())}", err=True)
        raise SystemExit(2) from None
    except click.exceptions.ClickException as exc:
        click.echo(f"uavplan: error: {one_line(exc.format_message())}", err=True)
        raise SystemExit(2) from None
    except click.exceptions.Abort:
        click.echo("uavplan: interrupted", err=True)
        raise SystemExit(130) from None
    except click.exceptions.Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except BrokenPipeError:
        raise SystemExit(0) from None
    sys.exit(0)
