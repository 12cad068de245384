#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora under fuzz/corpus/ from real samples: a session that
`pitwall record` writes, its camera JPEGs, a model file, the shipped tracks, studies and
keymaps, a donkeycar tub, and the Udacity wire conversation in both directions as websocket frames.

Usage: python3 fuzz/make-corpus.py PITWALL_BINARY
"""
import base64
import os
import shutil
import struct
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORPUS = os.path.join(ROOT, "fuzz", "corpus")


def put(target, name, data):
    folder = os.path.join(CORPUS, target)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def frame(payload, opcode=1, fin=True, mask=None):
    """One websocket frame; `mask` (4 bytes) for a client's frames, as RFC 6455 requires."""
    head = bytes([(0x80 if fin else 0) | opcode])
    n = len(payload)
    m = 0x80 if mask else 0
    if n < 126:
        head += bytes([m | n])
    elif n < 65536:
        head += bytes([m | 126]) + struct.pack(">H", n)
    else:
        head += bytes([m | 127]) + struct.pack(">Q", n)
    if mask:
        payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        head += mask
    return head + payload


def fragmented(text, mask):
    """A text message in 1016-byte frames, as the Unity sim's websocket-sharp writes it."""
    data = text.encode()
    parts = [data[i:i + 1016] for i in range(0, len(data), 1016)] or [b""]
    out = b""
    for i, part in enumerate(parts):
        out += frame(part, opcode=1 if i == 0 else 0, fin=i == len(parts) - 1, mask=mask)
    return out


def main():
    pitwall = sys.argv[1]
    shutil.rmtree(CORPUS, ignore_errors=True)
    work = tempfile.mkdtemp()
    session = os.path.join(work, "s")
    subprocess.run([pitwall, "record", "--expert", "--track", "lake", "--speed", "20",
                    "--laps", "1", "--out", session], check=True, stdout=subprocess.DEVNULL)
    model = os.path.join(work, "m.safetensors")
    subprocess.run([pitwall, "train", session, "--epochs", "1", "--out", model], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def text(name):
        with open(os.path.join(session, name)) as f:
            return f.read()

    log = text("driving_log.csv").splitlines(keepends=True)
    frames = text("frames.csv").splitlines(keepends=True)
    put("driving_log", "pitwall", "".join(log[:12]))
    put("driving_log", "udacity-2016", "center,left,right,steering,throttle,brake,speed\n"
        "IMG/center_2016_12_01_13_30_48_287.jpg, IMG/left_2016_12_01_13_30_48_287.jpg, "
        "IMG/right_2016_12_01_13_30_48_287.jpg, 0, 0, 0, 22.14829\n")
    put("driving_log", "windows-paths", "C:\\Users\\me\\Desktop\\data\\IMG\\center_2017_01_"
        "10_19_55_14_123.jpg,C:\\Users\\me\\Desktop\\data\\IMG\\left_2017_01_10_19_55_14_123.jpg,"
        "C:\\Users\\me\\Desktop\\data\\IMG\\right_2017_01_10_19_55_14_123.jpg,-0.05,0.9,0,30.1\r\n")
    put("driving_log", "comma-decimals", "\ufeffIMG/center_1.jpg;IMG/left_1.jpg;IMG/right_1.jpg;"
        "0,25;0,5;0;12,5\n")
    put("frames_csv", "pitwall", "".join(frames[:4]))
    put("session_toml", "pitwall", text("session.toml"))
    range_ = '"range":{"start":0,"end":2}'
    edits = [
        '{"op":"delete",%s}' % range_,
        '{"op":"restore",%s}' % range_,
        '{"op":"set",%s,"labels":"steering","value":0.1}' % range_,
        '{"op":"scale",%s,"labels":"both","factor":1.5}' % range_,
        '{"op":"offset",%s,"labels":"throttle","delta":-0.2}' % range_,
        '{"op":"smooth",%s,"labels":"steering","smoothing":{"kind":"gaussian","sigma":2.0}}'
        % range_,
        '{"op":"smooth",%s,"labels":"steering","smoothing":{"kind":"moving_average","window":5}}'
        % range_,
        '{"op":"interpolate",%s,"labels":"steering"}' % range_,
        '{"op":"shift",%s,"labels":"both","frames":-3}' % range_,
        '{"op":"tag",%s,"tag":"wobble"}' % range_,
        '{"op":"untag",%s,"tag":"wobble"}' % range_,
        '{"op":"overdub",%s,"steering":[0.1,0.2]}' % range_,
    ]
    lines = ['{"rev":%d,"at":"2026-12-13T10:00:00.000Z","edit":%s}' % (i + 1, e)
             for i, e in enumerate(edits)]
    lines.append('{"rev":13,"at":"2026-12-13T10:00:01.000Z","undo":12}')
    lines.append('{"rev":14,"at":"2026-12-13T10:00:02.000Z","redo":12}')
    put("edits_journal", "every-kind", "\n".join(lines) + "\n")

    for name in sorted(os.listdir(os.path.join(ROOT, "src/sim/track/builtin"))):
        with open(os.path.join(ROOT, "src/sim/track/builtin", name), "rb") as f:
            put("track_file", name, f.read())
    for folder in ["studies", "tests/fixtures"]:
        for name in sorted(os.listdir(os.path.join(ROOT, folder))):
            if name.endswith("study.toml") or folder == "studies":
                with open(os.path.join(ROOT, folder, name), "rb") as f:
                    put("study_file", name, f.read())
    for name in sorted(n for n in os.listdir(os.path.join(ROOT, "keymaps")) if n.endswith(".toml")):
        with open(os.path.join(ROOT, "keymaps", name), "rb") as f:
            put("keymap_file", name, f.read())
    with open(model, "rb") as f:
        put("model_file", "trained.safetensors", f.read())

    images = sorted(os.listdir(os.path.join(session, "IMG")))
    jpegs = {}
    for camera in ["center", "left", "right"]:
        name = next(n for n in images if n.startswith(camera))
        with open(os.path.join(session, "IMG", name), "rb") as f:
            jpegs[camera] = f.read()
        put("camera_jpeg", camera + ".jpg", jpegs[camera])
    put("camera_jpeg", "truncated.jpg", jpegs["center"][: len(jpegs["center"]) // 2])

    image = base64.b64encode(jpegs["center"]).decode()
    telemetry = ('42["telemetry",{"steering_angle":"-1.2500","throttle":"0.2000",'
                 '"speed":"9.8765","image":"%s"}]' % image)
    packets = {
        "telemetry": telemetry,
        "manual": '42["telemetry",null]',
        "ping": "2",
        "pong": "3",
        "open": '0{"sid":"0123456789abcdef","upgrades":[],"pingInterval":25000,"pingTimeout":60000}',
        "connect": "40",
        "steer": '42["steer",{"steering_angle":"0.1000","throttle":"0.3000"}]',
        "steer-numeric": '42["steer",{"steering_angle":0.1,"throttle":0.3}]',
        "sim-manual": '42["manual",{}]',
        "close": "41",
    }
    for name, packet in packets.items():
        put("udacity_packet", name, packet)
    mask = b"\x12\x34\x56\x78"
    sim_side = (fragmented(telemetry, mask) + fragmented("2", mask)
                + fragmented('42["telemetry",null]', mask) + fragmented(telemetry, mask)
                + frame(b"\x03\xe8", opcode=8, mask=mask))
    put("udacity_server", "unity-session", sim_side)
    put("udacity_server", "with-upgrade", b"GET /socket.io/?EIO=4&transport=websocket "
        b"HTTP/1.1\r\nHost: 127.0.0.1:4567\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        + fragmented(telemetry, mask))
    server_side = (frame(packets["open"].encode()) + frame(b"40") + frame(b"2")
                   + frame(packets["steer"].encode()) + frame(packets["steer-numeric"].encode())
                   + frame(b'42["manual",{}]') + frame(b"\x03\xe8", opcode=8))
    put("udacity_client", "drive-py-session", server_side)

    # A tub as pitwall exports it, and as donkeycar leaves one after its tub manager deleted
    # records and pitwall wrote its own deletions beside them.
    tub = os.path.join(work, "tub")
    subprocess.run([pitwall, "export", "--format", "tub", session, "--out", tub], check=True,
                   stdout=subprocess.DEVNULL)
    with open(os.path.join(tub, "manifest.json")) as f:
        manifest = f.read()
    with open(os.path.join(tub, "catalog_0.catalog")) as f:
        catalog = f.read().splitlines(keepends=True)
    put("tub_manifest", "exported", manifest)
    put("tub_manifest", "deleted", manifest.replace('"deleted_indexes": []',
                                                    '"deleted_indexes": [0, 2, 3]'))
    put("tub_manifest", "pitwall-deleted", manifest.replace(
        '"deleted_indexes": []', '"deleted_indexes": [0, 1]').replace(
        '"pitwall": {', '"pitwall": {"deleted_before": [0], "deleted_written": [0, 1], '))
    put("tub_catalog", "exported", "".join(catalog[:8]))
    put("tub_catalog", "torn", "".join(catalog[:3]) + catalog[3][:40])
    put("donkey_server", "gym-client", "".join([
        '{"msg_type": "get_scene_names"}', '{"msg_type": "load_scene", "scene_name": "lake"}',
        '{"msg_type": "car_config", "body_style": "donkey", "body_r": "255", "body_g": "72", '
        '"body_b": "0", "car_name": "pitwall", "font_size": "50"}',
        '{"msg_type": "control", "steering": "0.25", "throttle": "0.3", "brake": "0.0"}\n',
        '{"msg_type": "reset_car"}', '{"msg_type": "control", "steering": "-0,5", '
        '"throttle": "-0.2", "brake": "0.0"}', '{"msg_type": "exit_scene"}']))
    image = base64.b64encode(jpegs["center"]).decode()
    put("donkey_client", "sdsandbox", "".join([
        '{"msg_type":"scene_selection_ready","loaded":"1"}\n',
        '{"msg_type":"scene_names","scene_names":["generated_road","warehouse"]}\n',
        '{"msg_type":"car_loaded"}\n',
        '{"msg_type":"telemetry","steering_angle":-0,25,"throttle":0,3,"speed":1,5,"image":"'
        + image + '","hit":"none","pos_x":1,5,"cte":0,125}\n',
        '{"msg_type":"telemetry","steering_angle":0.1,"throttle":0.3,"speed":2.0,"image":"'
        + image + '","hit":"wall","cte":-0.5}\n',
        '{"msg_type":"cross_start","lap_time":12.5}\n', '{"msg_type":"ping"}\n']))
    shutil.rmtree(work)


if __name__ == "__main__":
    main()
