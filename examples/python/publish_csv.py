#!/usr/bin/env python3
"""Publish a tip-acceleration CSV and/or impedance-sweep CSVs into a hubwatch set.

A worked example of a hardware publisher (see docs/hardware.md): replace `read_tip_csv` with
your DAQ's read loop and keep the rest. Needs `pip install iceoryx2==0.10.0`.

    python3 examples/python/publish_csv.py --prefix hubwatch_ --accel run.csv --rate-hz 1000
    python3 examples/python/publish_csv.py --sweep bolt4.csv --sweep bolt9.csv

The whole input is parsed and checked before anything is published, so a bad line is an error
naming file and line and nothing of that file goes out. Exit codes: 0 done, 2 bad input,
3 no subscriber appeared in time, 1 transport errors.
"""

import argparse
import math
import os
import signal
import sys
import time

import iceoryx2 as iox2

# The ctypes classes come from a module, never from __main__ (DEAD-node pitfall).
from hubwatch_contract import (
    MAX_SWEEP_POINTS,
    AccelSample,
    ImpedancePoint,
    SweepHeader,
    create_node,
    open_accel,
    open_event,
    open_impedance,
)


class InputError(Exception):
    """Bad input: the message names the file and line."""


def _number(path, lineno, name, text):
    try:
        return float(text)
    except ValueError:
        raise InputError(f'{path}:{lineno}: field {name} = "{text}" is not a number') from None


def _records(path):
    """(line number, fields) of the data lines and the header fields; '#' lines are comments."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read: {e}") from None
    header, rows, meta = None, [], {}
    for i, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:]
            if "=" in body:
                k, v = body.split("=", 1)
                meta[k.strip()] = v.strip()
            continue
        fields = [x.strip() for x in s.split(",")]
        if header is None:
            header = fields
        elif len(fields) != len(header):
            raise InputError(f"{path}:{i}: {len(fields)} fields, the header has {len(header)}")
        else:
            rows.append((i, fields))
    if header is None:
        raise InputError(f"{path}: no header line")
    return header, rows, meta


def read_tip_csv(path):
    """The accel_mps2 column of a tip CSV (docs/csv.md). NaN/inf are passed on: the estimator
    rejects and counts such samples, exactly as offline `hubwatch estimate` does."""
    header, rows, _ = _records(path)
    if "accel_mps2" not in header:
        raise InputError(f"{path}: header has no accel_mps2 column")
    col = header.index("accel_mps2")
    return [_number(path, i, "accel_mps2", f[col]) for i, f in rows]


def read_sweep_csv(path):
    """(metadata, points) of a sweep CSV (docs/csv.md), checked: 1..1601 finite points,
    strictly increasing frequency."""
    header, rows, meta = _records(path)
    cols = []
    for name in ("freq_hz", "z_re_ohm", "z_im_ohm"):
        if name not in header:
            raise InputError(f"{path}: header has no {name} column")
        cols.append(header.index(name))
    pts = []
    for i, f in rows:
        fz, re, im = (_number(path, i, n, f[c]) for n, c in zip(("freq_hz", "z_re_ohm", "z_im_ohm"), cols))
        if not all(math.isfinite(v) for v in (fz, re, im)):
            raise InputError(f"{path}:{i}: non-finite value")
        if pts and fz <= pts[-1][0]:
            raise InputError(f"{path}:{i}: freq_hz {fz} does not increase")
        pts.append((fz, re, im))
    if not 1 <= len(pts) <= MAX_SWEEP_POINTS:
        raise InputError(f"{path}: {len(pts)} points, allowed 1..{MAX_SWEEP_POINTS}")
    if "bolt_id" not in meta:
        raise InputError(f"{path}: no '# bolt_id = N' metadata line")
    try:
        bolt = int(meta["bolt_id"])
        exc = float(meta.get("excitation_v", "1"))
    except ValueError:
        raise InputError(f"{path}: bad bolt_id or excitation_v metadata") from None
    return bolt, exc, pts


def wait_for_subscriber(svc, seconds, count=1):
    """Samples sent before a subscriber connects are lost (accel has no history)."""
    deadline = time.monotonic() + seconds
    while svc.dynamic_config.number_of_subscribers < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def publish_accel(node, args, values):
    svc = open_accel(node, args.sensor_id, args.rate_hz, args.buffer_s)
    ev = open_event(node, f"hubwatch/accel/{args.sensor_id}")
    pub = svc.publisher_builder().create()
    notifier = ev.notifier_builder().create()
    try:
        if args.wait_subscriber_s > 0 and not wait_for_subscriber(
                svc, args.wait_subscriber_s, args.subscribers):
            print(f"publish_csv: fewer than {args.subscribers} subscriber(s) on "
                  f"hubwatch/accel/{args.sensor_id} after {args.wait_subscriber_s} s",
                  file=sys.stderr)
            return 3
        pub.update_connections()
        period_ns = 0 if args.max else int(round(1e9 / args.rate_hz))
        t0 = time.monotonic_ns()
        for k, a in enumerate(values):
            if period_ns:
                due = t0 + k * period_ns
                while True:
                    left = due - time.monotonic_ns()
                    if left <= 0:
                        break
                    # sleep most of the wait, spin the last 200 µs for even pacing
                    if left > 200_000:
                        time.sleep((left - 200_000) / 1e9)
            sample = pub.loan_uninit()
            sample = sample.write_payload(
                AccelSample(seq=k, t_acq_ns=time.monotonic_ns(), accel_mps2=a,
                            sensor_id=args.sensor_id, flags=0))
            sample.send()
            notifier.notify()
        print(f"published {len(values)} accel samples on hubwatch/accel/{args.sensor_id} "
              f"seq 0..{len(values) - 1}")
        time.sleep(args.linger_s)
        return 0
    finally:
        del notifier, pub, ev, svc


def publish_sweeps(node, args, sweeps):
    seqs = {}
    ports = {}
    try:
        for path, (bolt, exc, pts) in sweeps:
            if bolt not in ports:
                svc = open_impedance(node, bolt)
                ev = open_event(node, f"hubwatch/impedance/{bolt}")
                pub = (svc.publisher_builder().initial_max_slice_len(MAX_SWEEP_POINTS)
                       .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo).create())
                ports[bolt] = (svc, ev, pub, ev.notifier_builder().create())
                if args.wait_subscriber_s > 0:
                    wait_for_subscriber(svc, args.wait_subscriber_s)
                pub.update_connections()
            _, _, pub, notifier = ports[bolt]
            seq = seqs.get(bolt, 0)
            sample = pub.loan_slice_uninit(len(pts))
            sample.user_header()[0] = SweepHeader(
                seq=seq, t_acq_ns=time.monotonic_ns(), bolt_id=bolt, n_points=len(pts),
                f_start_hz=pts[0][0], f_stop_hz=pts[-1][0], excitation_v=exc, flags=0,
                _reserved=0)
            payload = sample.payload()
            for i, (f, re, im) in enumerate(pts):
                payload[i] = ImpedancePoint(freq_hz=f, z_re_ohm=re, z_im_ohm=im)
            sample.assume_init().send()
            notifier.notify()
            seqs[bolt] = seq + 1
            print(f"published sweep {path} ({len(pts)} points) on hubwatch/impedance/{bolt} seq {seq}")
        time.sleep(args.linger_s)
        return 0
    finally:
        ports.clear()


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--prefix", default=os.environ.get("HUBWATCH_PREFIX", "hubwatch_"),
                   help="iceoryx2 prefix of the set (global.prefix in hubwatch.toml)")
    p.add_argument("--accel", help="tip CSV with an accel_mps2 column")
    p.add_argument("--sweep", action="append", default=[], help="sweep CSV (repeatable)")
    p.add_argument("--sensor-id", type=int, default=0)
    p.add_argument("--rate-hz", type=float, default=10000.0,
                   help="sample rate, Hz: must equal stream.accel_rate_hz of the set")
    p.add_argument("--buffer-s", type=float, default=1.0,
                   help="must equal stream.buffer_s of the set (part of the QoS)")
    p.add_argument("--max", action="store_true", help="publish as fast as possible")
    p.add_argument("--wait-subscriber-s", type=float, default=10.0,
                   help="wait this long for a subscriber before sending (0: do not wait)")
    p.add_argument("--subscribers", type=int, default=1,
                   help="accel: wait for this many subscribers (e.g. 2 with a recorder)")
    p.add_argument("--linger-s", type=float, default=0.0,
                   help="keep the ports open this long after the last message (a sample lives "
                        "in its publisher's memory: late readers need the publisher alive)")
    args = p.parse_args()
    if not args.accel and not args.sweep:
        p.error("give --accel and/or --sweep")

    # Parse everything first: bad input is an error before anything is published.
    try:
        values = read_tip_csv(args.accel) if args.accel else None
        sweeps = [(s, read_sweep_csv(s)) for s in args.sweep]
    except InputError as e:
        print(f"publish_csv: {e}", file=sys.stderr)
        return 2

    # SIGTERM ends like Ctrl-C, through the finally blocks, so the ports are dropped.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    node = create_node(args.prefix)
    try:
        rc = 0
        if sweeps:
            rc = publish_sweeps(node, args, sweeps)
        if values is not None and rc == 0:
            rc = publish_accel(node, args, values)
        return rc
    except KeyboardInterrupt:  # SIGINT from `hubwatch up` at shutdown
        return 130
    finally:
        del node


if __name__ == "__main__":
    sys.exit(main())
