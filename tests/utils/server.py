"""The server in a subprocess on a free port, to test over real HTTP (and kill it for real).

`neckstudy serve` is what a lab runs (migrations, first account, then uvicorn); it imports every CLI
command first, so tests that only need a real server over HTTP start uvicorn on the app directly.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

NECKSTUDY = Path(sys.executable).with_name("neckstudy")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class LiveServer:
    """One server process at a time on `database_url`; a restart keeps the database and data dir.

    `neckstudy=True` runs `neckstudy serve`; otherwise uvicorn serves `create_app()` on an already
    migrated database, and the caller creates the accounts it signs in with.
    """

    database_url: str
    data_dir: Path
    neckstudy: bool = False
    workers: int = 1  # uvicorn worker processes (neckstudy serve runs one)
    port: int = field(default_factory=free_port)
    process: subprocess.Popen[bytes] | None = None

    @property
    def command(self) -> list[str]:
        if self.neckstudy:
            return [str(NECKSTUDY), "serve"]
        app = [
            "--factory",
            "app.api.main:create_app",
            "--log-level",
            "warning",
            "--workers",
            f"{self.workers}",
        ]
        return [sys.executable, "-m", "uvicorn", *app, "--host", "127.0.0.1", "--port", str(self.port)]

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def admin_password(self) -> str:
        """The password `neckstudy serve` gave the first account (`admin`)."""
        return (self.data_dir / "initial-admin-password.txt").read_text().strip()

    def start(self, timeout: float = 60.0) -> None:
        assert self.process is None, "already running"
        env = os.environ | {
            "NECKSTUDY_DATABASE_URL": self.database_url,
            "NECKSTUDY_PORT": str(self.port),
            "NECKSTUDY_DATA_DIR": str(self.data_dir),
        }
        log = open(self.data_dir / "server.log", "ab")  # noqa: SIM115 - kept open by the child
        self.process = subprocess.Popen(self.command, env=env, stdout=log, stderr=log)
        log.close()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited with {self.process.returncode}:\n{self.log()}")
            try:
                if httpx.get(f"{self.base_url}/api/v1/health", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"server did not answer within {timeout} s:\n{self.log()}")

    def kill(self) -> None:
        """SIGKILL: no shutdown handlers, no flush; what is committed must survive."""
        assert self.process is not None
        os.kill(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)
        self.process = None

    def restart_after_kill(self) -> None:
        self.kill()
        self.start()

    def stop(self) -> None:
        if self.process is None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.kill(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=10)
        self.process = None

    def log(self) -> str:
        path = self.data_dir / "server.log"
        return path.read_text(errors="replace")[-4000:] if path.exists() else ""
