"""The participant's blinded view of its own session: labels and timing, never a controller."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import ParticipantSession
from app.api.schemas import ParticipantView
from app.db.models import Trial, utcnow
from app.db.session_flow import next_step

router = APIRouter(prefix="/participant", tags=["participant"])


@router.get("/view", response_model=ParticipantView, responses={401: {}})
def read_view(ss: ParticipantSession) -> ParticipantView:
    """What the participant's page shows now (authenticate with the session's participant token)."""
    step = next_step(ss)
    done = sum(b.status == "finished" for b in ss.blocks)
    total = len(ss.blocks)
    if step.kind == "finished" or step.block is None:
        return ParticipantView(status="finished", step="finished", tasks_done=done, tasks_total=total)
    if step.kind == "answer" and step.comparison is not None:
        return ParticipantView(
            status="answer",
            step="answer",
            task=step.block.task,
            labels=[step.comparison.first_label, step.comparison.second_label],
            tasks_done=done,
            tasks_total=total,
        )
    trial = step.trial
    assert trial is not None
    return ParticipantView(
        status="running" if trial.status == "running" else "waiting",
        step="familiarization" if trial.kind == "familiarization" else "trial",
        task=step.block.task,
        label=trial.label,
        duration_s=trial.duration_s,
        time_left_s=_time_left(trial),
        tasks_done=done,
        tasks_total=total,
    )


def _time_left(trial: Trial) -> float | None:
    """Seconds until a running trial's end by the server's clock (None unless it runs)."""
    if trial.status != "running" or trial.started_at is None:
        return None
    elapsed = (utcnow() - trial.started_at).total_seconds()
    return max(0.0, trial.duration_s - elapsed)
