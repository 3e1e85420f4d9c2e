#!/usr/bin/env python3
"""Subscribe to hubwatch/tip and hubwatch/bolts of a running set with the generated module
(examples/python/hubwatch_contract.py, `hubwatch contract --python`) and print every message
as a JSON line: {"service", "fields"}, until N tip estimates and M bolt statuses arrived (or
the timeout). Used by tests/interop.rs."""

import ctypes
import json
import sys
import time

import hubwatch_contract as hw


def fields(m):
    return {name: getattr(m, name) for name, _ in m._fields_ if name != "_reserved"}


def main():
    prefix, rate_hz, buffer_s, n_tip, n_bolts = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    node = hw.create_node(prefix)
    tip_svc = hw.open_tip(node, rate_hz, buffer_s)
    bolt_svc = hw.open_bolts(node)
    tip = tip_svc.subscriber_builder().create()
    bolts = bolt_svc.subscriber_builder().create()
    got_tip = got_bolts = 0
    deadline = time.monotonic() + 20.0
    try:
        while (got_tip < n_tip or got_bolts < n_bolts) and time.monotonic() < deadline:
            idle = True
            for sub, name in ((tip, hw.TIP), (bolts, hw.BOLTS)):
                while True:
                    s = sub.receive()
                    if s is None:
                        break
                    idle = False
                    m = s.payload().contents
                    print(json.dumps({"service": name, "fields": fields(m)}), flush=True)
                    if name == hw.TIP:
                        got_tip += 1
                    else:
                        got_bolts += 1
                    del s
            if idle:
                time.sleep(0.001)
    finally:
        del tip, bolts, tip_svc, bolt_svc, node
    assert ctypes.sizeof(hw.BoltStatus) == 88
    return 0 if got_tip >= n_tip and got_bolts >= n_bolts else 1


if __name__ == "__main__":
    sys.exit(main())
