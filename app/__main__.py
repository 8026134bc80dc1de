"""``python -m app``: serve, or ``python -m app upgrade``: migrate the database and exit.

Serving reads GEODESY_HOST, GEODESY_PORT (127.0.0.1:8000), GEODESY_WORKERS (processes),
GEODESY_MAX_CONNECTIONS (per process, then 503), GEODESY_KEEP_ALIVE_S and
GEODESY_HEADER_TIMEOUT_S (:mod:`app.protocol`); every other setting is read by each
process (``app.config.Settings``).
"""

import sys
from functools import partial

import uvicorn

from app.config import Settings
from app.db import Database
from app.protocol import GuardedH11Protocol

settings = Settings()
if sys.argv[1:] == ["upgrade"]:
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url)
    db.upgrade()
    print(f"database at revision {db.revision()}")
elif sys.argv[1:]:
    sys.exit(f"usage: python -m app [upgrade]; got {' '.join(sys.argv[1:])}")
else:
    uvicorn.run(
        "app.main:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        workers=settings.workers,
        limit_concurrency=settings.max_connections,
        timeout_keep_alive=settings.keep_alive_s,
        # any protocol factory will do (uvicorn calls it with its config and state)
        http=partial(GuardedH11Protocol, header_timeout_s=settings.header_timeout_s),  # type: ignore[arg-type]
        server_header=False,
    )
