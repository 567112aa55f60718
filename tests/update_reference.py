"""Regenerate tests/reference/metrics.json from a run's results (deliberate update only).

    .venv/bin/python tests/update_reference.py [results/metrics/metrics.json]
"""

import json
import sys
from pathlib import Path

src = Path(sys.argv[1] if len(sys.argv) > 1 else "results/metrics/metrics.json")
m = json.loads(src.read_text())
ref = {k: m[k] for k in ("variance_explained", "noise_var", "table1", "table1_vs_truth",
                         "table1_noise_free")}
out = Path(__file__).parent / "reference" / "metrics.json"
out.write_text(json.dumps(ref, indent=2, sort_keys=True) + "\n")
print(f"wrote {out}")
