"""Settings from environment variables (prefix NECKSTUDY_), with embedded defaults."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic_settings import BaseSettings, SettingsConfigDict

PROJECT_ROOT = Path(__file__).resolve().parent.parent


class Settings(BaseSettings):
    """One place for configuration; everything else receives it."""

    model_config = SettingsConfigDict(env_prefix="NECKSTUDY_", extra="ignore")

    DATABASE_URL: str = "sqlite:///./neckstudy.db"
    HOST: str = "127.0.0.1"
    PORT: int = 8000
    # Where the server writes trial recordings, training runs and reports.
    DATA_DIR: Path = Path("./neckstudy-data")
    # The lab's eye-head recordings (read only); defaults to the workspace's shared data.
    RECORDINGS_DIR: Path = PROJECT_ROOT.parent / "shared" / "data" / "vr_eye_head"
    # Folder of YAML protocols loaded on start.
    PROTOCOLS_DIR: Path = PROJECT_ROOT / "study_protocols"
    TOKEN_TTL_HOURS: int = 12


@lru_cache
def get_settings() -> Settings:
    return Settings()
