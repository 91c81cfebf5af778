"""Synthetic participants: an eye–head coordination model that produces raw-format recordings.

`model` holds the parameters, their ranges and the movement laws; `participant` the model itself
(batch and online run the same code); `generate` the batch trials and files; `online` the live
form; `calibration` the statistics that compare synthetic with real recordings.
"""

from app.gaze.synthetic.calibration import gaze_statistics
from app.gaze.synthetic.generate import (
    SyntheticTrial,
    draw_participant,
    generate_session,
    generate_trial,
    participant_id,
    write_score_record,
    write_trial,
)
from app.gaze.synthetic.model import PARAM_RANGES, ParticipantParams, draw_params
from app.gaze.synthetic.online import OnlineParticipant
from app.gaze.synthetic.participant import Participant, Plan, Samples, perceive

__all__ = [
    "PARAM_RANGES",
    "OnlineParticipant",
    "Participant",
    "ParticipantParams",
    "Plan",
    "Samples",
    "SyntheticTrial",
    "draw_params",
    "draw_participant",
    "gaze_statistics",
    "generate_session",
    "generate_trial",
    "participant_id",
    "perceive",
    "write_score_record",
    "write_trial",
]
