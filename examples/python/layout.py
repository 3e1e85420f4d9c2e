#!/usr/bin/env python3
"""Print the ctypes contract as JSON (type name, size, alignment, field offsets) so a test can
compare it with `hubwatch contract --json`."""

import ctypes
import json

from hubwatch_contract import CONTRACT_TYPES

out = []
for cls in CONTRACT_TYPES:
    out.append({
        "rust_name": cls.__name__,
        "type_name": cls.type_name(),
        "size": ctypes.sizeof(cls),
        "align": ctypes.alignment(cls),
        "fields": [{"name": n, "offset": getattr(cls, n).offset, "size": getattr(cls, n).size}
                   for n, _ in cls._fields_],
    })
print(json.dumps(out))
