"""A minimal server written the way Udacity's drive.py is (python-socketio 4.x on eventlet),
with a fixed steering and a PI speed controller instead of a model. It answers every telemetry
with a `steer` of string values and null telemetry with `manual`, and after N telemetry messages
prints a JSON line and exits. Usage: drive_py_server.py PORT N
"""
import json
import os
import sys

import eventlet
import eventlet.wsgi
import socketio

port, wanted = int(sys.argv[1]), int(sys.argv[2])
sio = socketio.Server(async_mode="eventlet")
app = socketio.WSGIApp(sio)
state = {"telemetry": 0, "images": 0, "max_speed": 0.0}
integral = [0.0]


@sio.on("telemetry")
def telemetry(sid, data):
    if not data:
        sio.emit("manual", data={}, skip_sid=True)
        return
    state["telemetry"] += 1
    speed = float(data["speed"])
    state["max_speed"] = max(state["max_speed"], speed)
    if data["image"].startswith("/9j/"):
        state["images"] += 1
    error = 9.0 - speed
    integral[0] += error
    throttle = 0.1 * error + 0.002 * integral[0]
    sio.emit("steer", data={"steering_angle": str(0.02), "throttle": str(throttle)}, skip_sid=True)
    if state["telemetry"] >= wanted:
        print(json.dumps(state), flush=True)
        os._exit(0)


@sio.on("connect")
def connect(sid, environ):
    sio.emit("steer", data={"steering_angle": "0", "throttle": "0"}, skip_sid=True)


eventlet.wsgi.server(eventlet.listen(("127.0.0.1", port)), app, log_output=False)
