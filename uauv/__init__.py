"""The ground-station package lives in gcs-scripts/uauv/; this shim makes `python -m uauv.campaign`
(and `import uauv.harness`) work from the repository root as well as from gcs-scripts/."""

import os

__path__.append(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                             "gcs-scripts", "uauv"))
