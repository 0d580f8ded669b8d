"""`uavplan report DIR`: the interactive HTML report of a plan or compare folder."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import click

from ..errors import UserError


def report_module() -> ModuleType:
    """uavplan.viz.report, or a one-line error when plotly is missing."""
    try:
        from ..viz import report
    except ImportError as exc:
        raise UserError(f"reports need plotly (pip install 'uavplan[report]'): {exc}") from None
    return report


def stamped(page: str, sha256: str | None) -> str:
    """A report page recording the hash of the plan.json it shows (a meta tag in its head)."""
    if sha256 is None or "<head>" not in page:
        return page
    return page.replace("<head>", f'<head>\n<meta name="plan_sha256" content="{sha256}">', 1)


def stale_warning(folder: Path, sha256: str) -> str | None:
    """The one-line warning naming a plan folder's mission files made from another plan."""
    from ..export.provenance import foreign

    others = [f for f in foreign(folder, sha256) if f.name != "report.html"]
    if not others:
        return None
    return (f"uavplan: WARNING: {', '.join(map(str, others))} belong to another plan than"
            f" {folder / 'plan.json'}: export again (`uavplan export`) or remove them")


def write_folder_report(directory: str | Path) -> Path:
    """DIR/report.html for a plan folder (plan.json) or a compare folder (campaign.sqlite)."""
    from ..experiment.campaign import load_campaign
    from ..experiment.outputs import CampaignResults
    from ..experiment.store import STORE_NAME
    from ..files import write_atomic
    from ..planning.planfile import read_plan

    folder = Path(directory)
    if not folder.is_dir():
        raise UserError(f"{folder}: {'not a folder' if folder.exists() else 'no such folder'}")
    report = report_module()
    if (folder / "plan.json").is_file():
        from ..planning.planfile import plan_file_hash

        sha256 = plan_file_hash(folder / "plan.json")
        page = stamped(report.plan_report(read_plan(folder / "plan.json")), sha256)
        warning = stale_warning(folder, sha256)
        if warning:
            click.echo(warning, err=True)
    elif (folder / "fleet.json").is_file():
        page = report.fleet_report(_fleet_plans(folder), _text(folder / "fleet.md"))
    elif (folder / STORE_NAME).is_file():
        page = report.campaign_report(CampaignResults.of(*load_campaign(folder)))
    else:
        raise UserError(f"{folder}: not a plan folder (plan.json), a fleet folder (fleet.json)"
                        f" nor a compare folder ({STORE_NAME})")
    out = folder / "report.html"
    write_atomic(out, page)
    return out


def _fleet_plans(folder: Path) -> list[tuple[str, object]]:
    """The planned flights of a fleet folder, in fleet.json's order, read back and checked."""
    import json

    from ..planning.planfile import read_plan

    try:
        flights = json.loads(_text(folder / "fleet.json"))["flights"]
        names = [f["name"] for f in flights if f["feasible"]]
    except (ValueError, KeyError, TypeError):
        raise UserError(f"{folder}/fleet.json: not a fleet summary (as `uavplan fleet` writes"
                        f" it)") from None
    if not names:
        raise UserError(f"{folder}/fleet.json: no planned flight to show")
    return [(name, read_plan(folder / name / "plan.json")) for name in names]


def _text(path: Path) -> str:
    """A small text file of a fleet folder."""
    from ..files import read_text_file
    from ..limits import MAX_PLAN_BYTES

    return read_text_file(path, "fleet file", MAX_PLAN_BYTES)


@click.command("report")
@click.argument("directory", metavar="DIR", type=click.Path())
def report_cmd(directory: str) -> None:
    """Write DIR/report.html (self-contained, opens offline) for a plan, fleet or compare
    folder."""
    out = write_folder_report(directory)
    click.echo(f"written      {out} ({out.stat().st_size / 1e6:.1f} MB)")
