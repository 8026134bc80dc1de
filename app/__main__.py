"""``python -m app``: serve on GEODESY_HOST:GEODESY_PORT (127.0.0.1:8000 by default)."""

import uvicorn

from app.config import Settings

settings = Settings()
uvicorn.run("app.main:create_app", factory=True, host=settings.host, port=settings.port)
