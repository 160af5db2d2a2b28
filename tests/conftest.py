"""Flight tests: the real `sitl run` binary over real UDP with pymavlink and MAVSDK.

The fixtures (vehicle, module_vehicle, sitl_factory, mavsdk_sitl) and the waits live in
gcs-scripts/uauv/ so users can reuse them in their own CI; see docs/flight-tests.md.
"""

import sys
from pathlib import Path

GCS_SCRIPTS = Path(__file__).resolve().parent.parent / "gcs-scripts"
if str(GCS_SCRIPTS) not in sys.path:
    sys.path.insert(0, str(GCS_SCRIPTS))

pytest_plugins = ["uauv.pytest_plugin"]
