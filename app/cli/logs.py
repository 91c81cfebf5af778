"""The server's log configuration: uvicorn's own, with tokens kept out of every line.

Browsers cannot set headers on a WebSocket, so the 3D views and the prediction stream carry their
token in the URL's query (`?token=`), and uvicorn logs each WebSocket's path. A log is read, copied
and kept far longer than a token should be usable.
"""

from __future__ import annotations

import copy
import logging
import re
from typing import Any

from uvicorn.config import LOGGING_CONFIG

_TOKEN = re.compile(r"(?i)((?:^|[?&])(?:token|access_token)=)[^&\s\"']+")
HIDDEN = "<hidden>"


def redact(text: str) -> str:
    return _TOKEN.sub(rf"\1{HIDDEN}", text)


class RedactTokens(logging.Filter):
    """Replaces the value of every `token=` query parameter in a record's message and arguments."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(redact(a) if isinstance(a, str) else a for a in record.args)
        elif isinstance(record.args, dict):
            record.args = {k: redact(v) if isinstance(v, str) else v for k, v in record.args.items()}
        return True


def log_config() -> dict[str, Any]:
    """uvicorn's default configuration with `RedactTokens` on both of its handlers."""
    config = copy.deepcopy(LOGGING_CONFIG)
    config["filters"] = {"redact_tokens": {"()": RedactTokens}}
    for handler in config["handlers"].values():
        handler["filters"] = ["redact_tokens"]
    return config
