"""Train the CADRL baseline (thin entry; the work is in ssw.policies.cadrl_train).

python train/train_cadrl.py --out runs/cadrl --max-seconds 1500 --crowd-sizes 4 8 12
python train/train_cadrl.py --config train/cadrl.json --out assets/policies/cadrl
"""

from __future__ import annotations

import logging
import sys

from ssw.policies.cadrl_train import main

if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    try:
        sys.exit(main(sys.argv[1:]))
    except (ValueError, OSError) as e:
        print(f"train_cadrl: error: {e}", file=sys.stderr)
        sys.exit(1)
