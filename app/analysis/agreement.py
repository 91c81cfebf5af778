"""Agreement of VR and exo preferences: how many participants prefer the same controller on the brace.

See `DEFINITION` (also returned with the data, so the dashboard and the report state it).
"""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from app.analysis.figures import new_figure
from app.analysis.preferences import GROUP_TITLES, favourites, points_by_participant
from app.analysis.records import StudyRecords

DEFINITION = (
    "Participants are matched across the two studies by participant code. A participant's VR favourites"
    " in a task group (all VR tasks, pursuit, search) are the controllers with the most VR points summed"
    " over the group's tasks they finished; their exo favourites are the controllers with the most exo"
    " points (the exo knockout's winner, or all controllers tied with it). Their preferences agree in the"
    " group when the two sets share a controller, and agree uniquely when both sets are the same single"
    " controller. A participant counts in a group only if they finished the exo task and at least one of"
    " the group's tasks; a VR favourite the exo study never compared cannot agree."
)

# Overall first, then the groups (the order the paper reports them in).
GROUPS = ("vr", "pursuit", "search")


def agreement(vr: StudyRecords, exo: StudyRecords) -> dict[str, Any]:
    """Per group: participants compared, how many agree and how many agree uniquely.

    With favourites as in `DEFINITION`, participant p in group g: agree <=> VR favourites(p, g) and exo
    favourites(p) share a controller; unique <=> both are the same one-controller set.

    Returns:
        {"vr_study", "exo_study", "definition", "groups": {group: {"participants", "agree", "unique"}},
         "participants": [{"participant", "exo": favourites, "vr": {group: favourites | None},
         "agree": {group: bool | None}, "unique": {group: bool | None}}]}

    Raises:
        ValueError: if `vr` is not a VR study or `exo` not an exo study.
    """
    if vr.study.layer != "vr" or exo.study.layer != "exo":
        raise ValueError(
            f"agreement compares a vr study with an exo study; got {vr.study.name!r} ({vr.study.layer})"
            f" and {exo.study.name!r} ({exo.study.layer})"
        )
    exo_favourites = {
        code: favourites(points) for code, (_, points) in points_by_participant(exo, exo.study.tasks).items()
    }
    groups = {g: t for g, t in vr.task_groups().items() if g in GROUPS}
    vr_points = {g: points_by_participant(vr, tasks) for g, tasks in groups.items()}
    participants = []
    for code in vr.participants():
        if code not in exo_favourites:
            continue
        entry: dict[str, Any] = {
            "participant": code,
            "exo": exo_favourites[code],
            "vr": {},
            "agree": {},
            "unique": {},
        }
        for g in groups:
            if code not in vr_points[g]:
                entry["vr"][g] = entry["agree"][g] = entry["unique"][g] = None
                continue
            mine = favourites(vr_points[g][code][1])
            entry["vr"][g] = mine
            entry["agree"][g] = bool(set(mine) & set(exo_favourites[code]))
            entry["unique"][g] = len(mine) == 1 and mine == exo_favourites[code]
        participants.append(entry)
    counts = {
        g: {
            "participants": sum(p["agree"][g] is not None for p in participants),
            "agree": sum(p["agree"][g] is True for p in participants),
            "unique": sum(p["unique"][g] is True for p in participants),
        }
        for g in GROUPS
        if g in groups
    }
    return {
        "vr_study": vr.study.name,
        "exo_study": exo.study.name,
        "definition": DEFINITION,
        "groups": counts,
        "participants": participants,
    }


def agreement_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        {
            "participant": p["participant"],
            "group": g,
            "vr_favourites": " ".join(p["vr"][g] or []),
            "exo_favourites": " ".join(p["exo"]),
            "agree": p["agree"][g],
            "unique": p["unique"][g],
        }
        for p in data["participants"]
        for g in data["groups"]
    ]


def plot_agreement(data: dict[str, Any]) -> Figure:
    """Participants by groups: green where they agree, red where not, grey where not comparable."""
    groups, people = list(data["groups"]), data["participants"]
    fig = new_figure(2.4 * max(len(groups), 1) + 2.4, 0.3 * len(people) + 1.8)
    ax = fig.add_subplot()
    colours = {True: "#7fc97f", False: "#f0877f", None: "#dddddd"}
    for i, p in enumerate(people):
        y = len(people) - 1 - i
        for j, g in enumerate(groups):
            ax.add_patch(Rectangle((j, y), 1, 1, facecolor=colours[p["agree"][g]], edgecolor="white"))
            text = "-" if p["vr"][g] is None else f"{'/'.join(p['vr'][g]) or '?'} | {'/'.join(p['exo'])}"
            weight = "bold" if p["unique"][g] else "normal"
            ax.text(j + 0.5, y + 0.5, text, ha="center", va="center", fontsize=7, fontweight=weight)
    ax.set_xlim(0, max(len(groups), 1))
    ax.set_ylim(0, max(len(people), 1))
    ax.set_xticks(
        [j + 0.5 for j in range(len(groups))],
        [
            f"{GROUP_TITLES[g]}\n{data['groups'][g]['agree']} of {data['groups'][g]['participants']} agree"
            for g in groups
        ],
    )
    ax.set_yticks([len(people) - 0.5 - i for i in range(len(people))], [p["participant"] for p in people])
    ax.tick_params(length=0)
    for side in ax.spines.values():
        side.set_visible(False)
    ax.set_title("VR favourites | exo favourites (bold: the same single controller)", fontsize=9)
    return fig
