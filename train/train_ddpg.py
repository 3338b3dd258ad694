"""Train the paper's ego or social DDPG policy (thin entry; the work is in ssw.rl.trainer).

    python -m train.train_ddpg --policy ego --run-dir runs/ego
    python -m train.train_ddpg --policy social --init runs/ego/policy_best.pt --run-dir runs/social
    python -m train.train_ddpg --policy ego --run-dir runs/ego --resume

Same arguments as ``ssw train`` (see ssw.commands.train).
"""

from __future__ import annotations

import argparse
import logging
import sys

from ssw.commands.train import add_arguments, run

if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    parser = argparse.ArgumentParser(prog="train_ddpg", description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        sys.exit(run(parser.parse_args()))
    except (ValueError, OSError, KeyError, RuntimeError) as e:
        print(
            f"train_ddpg: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}",
            file=sys.stderr,
        )
        sys.exit(1)
