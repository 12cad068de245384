"""donkeycar's own tub code, for pitwall's interop test.

    donkey_tub.py write TUB N     write N records with real JPEGs through TubWriter, three
                                  catalogs of 100, then delete records 5, 6 and 7 as donkeycar's
                                  tub manager does
    donkey_tub.py dump TUB        one JSON line per record that donkeycar's Tub iterates, then
                                  a last line {"len": len(tub)}
"""
import contextlib
import json
import sys
import time

import numpy as np

# donkeycar prints its banner on import; stdout carries only the records.
with contextlib.redirect_stdout(sys.stderr):
    from donkeycar.parts.tub_v2 import Tub, TubWriter

INPUTS = ['cam/image_array', 'user/angle', 'user/throttle', 'user/mode',
          'pilot/angle', 'pilot/throttle']
TYPES = ['image_array', 'float', 'float', 'str', 'float', 'float']


def frame(i):
    y, x = np.mgrid[0:120, 0:160]
    rgb = np.stack([(x + 3 * i) % 256, (2 * y + i) % 256, ((x ^ y) + 5 * i) % 256], axis=-1)
    return rgb.astype(np.uint8)


def write(path, n):
    writer = TubWriter(path, inputs=INPUTS, types=TYPES, max_catalog_len=100)
    for i in range(n):
        angle = round(float(np.sin(i / 15.0)) * 0.8, 4)
        throttle = round(0.3 + 0.001 * i, 4)
        piloted = i % 10 == 4
        mode = 'local_angle' if piloted else 'user'
        pilot = (round(-angle / 2, 4), 0.25) if piloted else (None, None)
        writer.run(frame(i), angle, throttle, mode, *pilot)
        time.sleep(0.002)
    writer.tub.delete_records([5, 6, 7])
    writer.close()


def dump(path):
    tub = Tub(path, read_only=True)
    for record in tub:
        print(json.dumps({key: record.get(key) for key in
                          ['_index', 'cam/image_array', 'user/angle', 'user/throttle',
                           'user/mode', 'pilot/angle', 'pilot/throttle', '_timestamp_ms']}))
    print(json.dumps({'len': len(tub)}))


if __name__ == '__main__':
    command, tub = sys.argv[1], sys.argv[2]
    if command == 'write':
        write(tub, int(sys.argv[3]))
    elif command == 'dump':
        dump(tub)
    else:
        sys.exit(f'unknown command {command}')
