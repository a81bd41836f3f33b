"""The center's REST API (FastAPI under uvicorn, inside the center process)."""

from .app import ApiServer, create_app
from .deps import MissionBackend

__all__ = ["ApiServer", "MissionBackend", "create_app"]
