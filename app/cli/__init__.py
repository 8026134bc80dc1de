"""``geodesy monitor``: monitoring networks from the command line, on the service's store.

The commands use the service layer (:class:`app.services.networks.NetworkService`) on the
same data directory and database as the service (``GEODESY_DATA_DIR``,
``GEODESY_DATABASE_URL``, or ``--data-dir`` / ``--database-url``), so a network created
here is the one the dashboard shows, and the other way round. The package registers
this module's :func:`monitor` under the ``geodesy`` command (entry-point group
``geodesy.commands``). Webhook deliveries of the alerts an ingest raises are queued in
the database; the service's workers send them.

Exit codes as for ``geodesy``: 0 success, 2 usage (no such network, a name taken),
3 invalid input (every file is still tried; the bad ones are listed), 4 an analysis
that did not converge.

Modules: :mod:`.parser`, :mod:`.networks` (init, ingest, import), :mod:`.status`
(alerts, status, report) and :mod:`.main` (the commands, :func:`exit_code`).
"""

from app.cli.main import COMMANDS, exit_code, monitor
from app.cli.parser import parser

__all__ = ["COMMANDS", "exit_code", "monitor", "parser"]
