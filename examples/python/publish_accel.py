#!/usr/bin/env python3
"""A template live accelerometer publisher for hubwatch (see docs/hardware.md).

`read_block()` stands in for a DAQ driver: it returns the samples acquired since the last call
(here a synthetic 6 Hz swing plus noise). Samples go out in blocks, as a DAQ delivers them,
each stamped with its own acquisition time t0 + k/rate on CLOCK_MONOTONIC, never in the future.
Needs `pip install iceoryx2==0.10.0`; the prefix comes from --prefix or HUBWATCH_PREFIX.

    python3 examples/python/publish_accel.py --rate-hz 10000 [--count N]
"""

import argparse
import math
import os
import random
import signal
import sys
import time

from hubwatch_contract import AccelSample, create_node, open_accel, open_event


def read_block(k0, n, rate_hz, rng):
    """Replace with your DAQ read: n samples, m/s², starting at sample index k0."""
    return [3.0 * math.sin(2 * math.pi * 6.0 * (k0 + i) / rate_hz) + rng.gauss(0.0, 0.5)
            for i in range(n)]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--prefix", default=os.environ.get("HUBWATCH_PREFIX", "hubwatch_"))
    p.add_argument("--sensor-id", type=int, default=0)
    p.add_argument("--rate-hz", type=float, default=10000.0,
                   help="must equal stream.accel_rate_hz of the set")
    p.add_argument("--buffer-s", type=float, default=1.0, help="must equal stream.buffer_s")
    p.add_argument("--block-s", type=float, default=0.005, help="DAQ block length, s")
    p.add_argument("--count", type=int, default=0, help="stop after N samples (0: run on)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()

    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    rng = random.Random(args.seed)
    node = create_node(args.prefix)
    svc = open_accel(node, args.sensor_id, args.rate_hz, args.buffer_s)
    ev = open_event(node, f"hubwatch/accel/{args.sensor_id}")
    pub = svc.publisher_builder().create()
    notifier = ev.notifier_builder().create()
    sent = 0
    try:
        period_ns = 1e9 / args.rate_hz
        t0 = time.monotonic_ns()
        while args.count == 0 or sent < args.count:
            time.sleep(args.block_s)
            # Every sample whose acquisition time has passed is in this block.
            due = int((time.monotonic_ns() - t0) / period_ns) + 1
            if args.count:
                due = min(due, args.count)
            block = read_block(sent, due - sent, args.rate_hz, rng)
            for i, a in enumerate(block):
                k = sent + i
                pub.loan_uninit().write_payload(
                    AccelSample(seq=k, t_acq_ns=t0 + int(k * period_ns), accel_mps2=a,
                                sensor_id=args.sensor_id, flags=0)).send()
            sent = due
            notifier.notify()  # one wake-up per block: consumers drain everything
        time.sleep(0.5)  # unread samples live in this publisher's memory
        print(f"published {sent} samples on hubwatch/accel/{args.sensor_id}")
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        del notifier, pub, ev, svc, node


if __name__ == "__main__":
    sys.exit(main())
