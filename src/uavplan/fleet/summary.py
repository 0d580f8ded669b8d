"""A fleet's summary: fleet.json (every flight's delay and length against its solo plan, the
pairwise separation) and fleet.md, from a FleetResult."""

from __future__ import annotations

from typing import Any

from .planner import FleetResult, trajectory


def fleet_summary(result: FleetResult) -> dict[str, Any]:
    """The fleet.json layout."""
    flights = []
    for f in result.flights:
        status = "planned" if f.planned and f.delay_s == 0 else "moved" if f.planned else \
            "unplannable"
        flights.append({
            "name": f.name, "status": status, "feasible": f.planned,
            "departure": f.departure, "delay_s": f.delay_s, "departures_tried": f.tried,
            "length_m": f.length, "solo_length_m": f.solo_length,
            "length_ratio": None if not f.solo_length else f.length / f.solo_length,
            "conflicts_with": list(f.conflicts_with), "folder": f.name, "reused": f.reused})
    h, v = result.fleet.separation
    return {"fleet_file": result.fleet.source, "scenario": result.fleet.scenario,
            "separation_m": {"horizontal": h, "vertical": v},
            "flights": flights,
            "planned": sum(f.planned for f in result.flights),
            "unplannable": [f.name for f in result.flights if not f.planned],
            "total_delay_s": sum(f.delay_s for f in result.flights if f.planned),
            "conflicts": result.conflicts,
            "pairs": [p.to_dict() for p in result.pairs],
            "notes": {"pairs": "closest approach of every two planned flights at equal times"
                               " (horizontal, while vertically within the minimum), computed"
                               " exactly from their flown paths and times, independently of"
                               " the planner's intent checks"}}


def fleet_markdown(result: FleetResult) -> str:
    """fleet.md: one row a flight, then the closest pairs."""
    data = fleet_summary(result)
    lines = [f"# Fleet: {len(data['flights'])} flights over {data['scenario']}", "",
             f"Separation {data['separation_m']['horizontal']:g} m horizontal,"
             f" {data['separation_m']['vertical']:g} m vertical; planned"
             f" {data['planned']}/{len(data['flights'])}, total delay"
             f" {data['total_delay_s']:.1f} s, conflicts {data['conflicts']}.", "",
             "| flight | status | delay s | length m | solo m | ratio | conflicts with |",
             "|---|---|---:|---:|---:|---:|---|"]
    for f in data["flights"]:
        solo = "–" if f["solo_length_m"] is None else f"{f['solo_length_m']:.1f}"
        ratio = "–" if f["length_ratio"] is None else f"{f['length_ratio']:.4f}"
        lines.append(f"| {f['name']} | {f['status']} | {f['delay_s']:.1f} |"
                     f" {f['length_m']:.1f} | {solo} | {ratio} |"
                     f" {', '.join(f['conflicts_with']) or '–'} |")
    closest = sorted(result.pairs, key=lambda p: p.horizontal_m)[:10]
    if closest:
        first = min(trajectory(f.plan, f.name).times[0] for f in result.flights if f.planned)
        lines += ["", "Closest pairs (at equal times; s after the first departure):", "",
                  "| flights | min horizontal m | vertical m then | at s | conflict |",
                  "|---|---:|---:|---:|---|"]
        lines += [f"| {p.first}, {p.second} | {p.horizontal_m:.1f} | {p.vertical_m:.1f} |"
                  f" {p.time_s - first:.1f} | {'YES' if p.conflict else 'no'} |" for p in closest]
    return "\n".join(lines) + "\n"
