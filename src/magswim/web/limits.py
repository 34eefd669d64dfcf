"""Every bound the web app puts on what it is sent, in one place (docs/app.md, "Security model").

Each is checked before the input is parsed: a request body is counted as it arrives and cut at
its bound, a JSON document is read only below its bound, counts and rates are checked before
any work starts.
"""

from __future__ import annotations

from ..design.io import MAX_FILE_BYTES
from ..units import MAX_VALUE_CHARS

#: the largest JSON request body [bytes] (a whole design form is about 3 kB)
MAX_JSON_BYTES = 64 * 1024
#: the largest uploaded design file [bytes]: what ``magswim.load_design`` reads
MAX_UPLOAD_BYTES = MAX_FILE_BYTES
#: the longest value typed into one field [characters] (the core refuses longer ones too)
MAX_FIELD_CHARS = MAX_VALUE_CHARS
#: the most fields in one design form (the schema has fewer)
MAX_FIELDS = 200
#: the longest design name [characters] (the core's own bound)
MAX_NAME_CHARS = 200

#: browser sessions held at once (each may hold one robot link); the oldest idle one is dropped
#: for a new one, and a new one is refused when none has been idle for SESSION_IDLE_S
MAX_SESSIONS = 64
#: a session unused this long [s] may be dropped for a new one
SESSION_IDLE_S = 15 * 60
#: open websockets per session
MAX_SOCKETS_PER_SESSION = 4

#: design evaluations per session: a token bucket (burst, refill per second)
EVAL_BURST, EVAL_RATE = 40, 20.0
#: robot commands per session (set rpm, start, stop; the emergency stop is never limited)
COMMAND_BURST, COMMAND_RATE = 20, 10.0
#: other requests per session (files, lists, exports)
OTHER_BURST, OTHER_RATE = 60, 30.0
#: solves run at once (each takes a few ms; the rest wait in line)
MAX_CONCURRENT_SOLVES = 4

#: solver settings the live studio accepts (the CLI takes more: a solve here must stay short)
SOLVER_BOUNDS = {"solver.max_steps": 2_000_000, "solver.samples_per_period": 4000, "solver.average_cycles": 10,
                 "solver.max_periods": 2000}

#: sweeps: the most varied fields, characters of one --vary spec, points, sweeps running at once
MAX_VARY = 2
MAX_VARY_CHARS = 200
MAX_SWEEP_POINTS = 2000
MAX_SWEEPS_RUNNING = 1
#: finished sweeps kept listed in memory (their files stay in the data folder)
MAX_SWEEPS_LISTED = 50

#: points of a plotted curve sent to the browser (longer series are thinned)
MAX_PLOT_POINTS = 800
#: frames of the flap animation
ANIMATION_FRAMES = 48

#: a message received on a websocket [bytes]
MAX_WS_MESSAGE = 4096
#: telemetry history sent for the plots [s]
HISTORY_S = 300
#: telemetry pushed to a browser at most this often [Hz] (samples in between are batched)
PUSH_RATE_HZ = 5.0
#: files listed in one folder of the data folder
MAX_LISTED_FILES = 500
