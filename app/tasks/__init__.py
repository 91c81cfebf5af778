"""The four VR tasks and the symbol wall: seeded dynamics, gaze hit tests, scoring."""

from app.tasks.base import Task, TaskState
from app.tasks.pursuit import ArcPursuit, LinearPursuit
from app.tasks.run import DEFAULT_SEED, FRAME_DT, TASK_TYPES, TaskRun, make_task, run_task
from app.tasks.search import RapidSearch, RapidSearchAvoidance
from app.tasks.unity_random import UnityRandom

__all__ = [
    "DEFAULT_SEED",
    "FRAME_DT",
    "TASK_TYPES",
    "ArcPursuit",
    "LinearPursuit",
    "RapidSearch",
    "RapidSearchAvoidance",
    "Task",
    "TaskRun",
    "TaskState",
    "UnityRandom",
    "make_task",
    "run_task",
]
