"""A client of the Donkey simulator's protocol, written from gym-donkeycar's sources
(gym_donkeycar/core/client.py and envs/donkey_sim.py), standard library only.

    donkey_gym_client.py HOST PORT SCENE LAPS

It connects, waits for scene_selection_ready, asks for the scene names, loads SCENE, sends a
car_config and a cam_config as gym-donkeycar does once car_loaded arrives, then answers every
telemetry with a control written as gym-donkeycar writes it (JSON with the numbers as strings,
back to back without a newline), steering from the cross-track error, until LAPS laps have
crossed the start. One reset_car midway through the first lap starts the car over. Prints one
JSON line: what it saw.
"""
import base64
import json
import socket
import struct
import sys


def jpeg_size(data):
    """(width, height) from a JPEG's SOF0/SOF2 header."""
    assert data[:2] == b"\xff\xd8", "not a JPEG"
    i = 2
    while i < len(data):
        marker, length = data[i + 1], struct.unpack(">H", data[i + 2:i + 4])[0]
        if marker in (0xC0, 0xC2):
            height, width = struct.unpack(">HH", data[i + 5:i + 9])
            return width, height
        i += 2 + length
    raise ValueError("no frame header")


def main():
    host, port, scene, laps = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    sock = socket.create_connection((host, port))
    sock.settimeout(30)
    pending = b""
    seen = {"telemetry": 0, "laps": [], "sizes": set(), "hits": 0, "resets": 0,
            "scene_names": None, "max_cte": 0.0, "times": []}

    def send(message):
        sock.sendall(json.dumps(message).encode())

    def messages():
        nonlocal pending
        while True:
            while b"\n" in pending:
                line, pending = pending.split(b"\n", 1)
                if len(line) >= 2:
                    yield json.loads(line)
            chunk = sock.recv(1 << 18)
            if not chunk:
                return
            pending += chunk

    reset_done = False
    for m in messages():
        kind = m["msg_type"]
        if kind == "scene_selection_ready":
            send({"msg_type": "get_scene_names"})
        elif kind == "scene_names":
            seen["scene_names"] = m["scene_names"]
            send({"msg_type": "load_scene", "scene_name": scene})
        elif kind == "car_loaded":
            send({"msg_type": "car_config", "body_style": "donkey", "body_r": "255",
                  "body_g": "72", "body_b": "0", "car_name": "pitwall", "font_size": "50"})
            send({"msg_type": "cam_config", "fov": "0", "fish_eye_x": "0", "fish_eye_y": "0",
                  "img_w": "0", "img_h": "0", "img_d": "0", "img_enc": "JPG", "offset_x": "0",
                  "offset_y": "0", "offset_z": "0", "rot_x": "0"})
        elif kind == "cross_start":
            seen["laps"].append(m["lap_time"])
            if len(seen["laps"]) >= laps:
                break
        elif kind == "telemetry":
            seen["telemetry"] += 1
            seen["times"].append(m["time"])
            seen["sizes"].add(jpeg_size(base64.b64decode(m["image"])))
            seen["hits"] += m["hit"] != "none"
            seen["max_cte"] = max(seen["max_cte"], abs(m["cte"]))
            if not reset_done and m["time"] >= 5.0:
                reset_done = True
                seen["resets"] += 1
                send({"msg_type": "reset_car"})
            # cte is positive right of the centerline: steer left of it.
            steer = max(-1.0, min(1.0, -0.6 * m["cte"]))
            send({"msg_type": "control", "steering": str(steer), "throttle": "0.5",
                  "brake": "0.0"})
    send({"msg_type": "exit_scene"})
    sock.close()
    seen["sizes"] = sorted(seen["sizes"])
    times = seen.pop("times")
    steps = [b - a for a, b in zip(times, times[1:]) if b > a]
    seen["median_step_s"] = sorted(steps)[len(steps) // 2] if steps else None
    print(json.dumps(seen))


if __name__ == "__main__":
    main()
