"""A python-socketio 4.x client that behaves like the Unity simulator in autonomous mode.

It connects straight to WebSocket, emits telemetry with string values and a base64 JPEG on
connect and after every `steer` or `manual`, and exits after N steers, printing a JSON line.
Usage: unity_like_client.py URL JPEG_FILE N
"""
import base64
import json
import sys

import socketio

url, jpeg_file, wanted = sys.argv[1], sys.argv[2], int(sys.argv[3])
image = base64.b64encode(open(jpeg_file, "rb").read()).decode("ascii")
sio = socketio.Client(reconnection=False)
state = {"steers": 0, "manual": 0, "bad": 0, "sent": 0}


def telemetry():
    state["sent"] += 1
    speed = min(30.0, state["steers"] * 0.1)
    sio.emit("telemetry", {"steering_angle": "%.4f" % 1.25, "throttle": "0.2000",
                           "speed": "%.4f" % speed, "image": image})


@sio.event
def connect():
    telemetry()


@sio.on("steer")
def on_steer(data):
    # The Term 1 sim parses strings with float.Parse and dies on anything else.
    if not (isinstance(data.get("steering_angle"), str) and isinstance(data.get("throttle"), str)):
        state["bad"] += 1
    float(data["steering_angle"]), float(data["throttle"])
    state["steers"] += 1
    if state["steers"] == 5:
        state["sent"] += 1
        sio.emit("telemetry", None)  # the user grabs the keyboard once
    elif state["steers"] >= wanted:
        sio.disconnect()
    else:
        telemetry()


@sio.on("manual")
def on_manual(data):
    state["manual"] += 1
    telemetry()


sio.connect(url, transports=["websocket"])
sio.wait()
print(json.dumps(state))
