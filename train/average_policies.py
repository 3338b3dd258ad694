"""Parameter average of policy snapshots of one run or of fine-tunes of one policy
(see ssw.rl.averaging).

python -m train.average_policies OUT.pt SNAP1.pt SNAP2.pt [...]
"""

from __future__ import annotations

import argparse
import sys

from ssw.rl.averaging import average_policies

if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="average_policies", description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("snapshots", nargs="+")
    a = ap.parse_args()
    try:
        res = average_policies(a.out, a.snapshots)
    except (ValueError, OSError) as e:
        print(f"average_policies: error: {str(e).splitlines()[0]}", file=sys.stderr)
        sys.exit(1)
    steps = [s for _, s in res["meta"]["averaged_from"]]
    print(f"{a.out}: average of {len(steps)} snapshots at env steps {steps}")
