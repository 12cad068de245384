"""The Donkey simulator's side of a conversation, replayed from a message sequence written from
gym-donkeycar's sources (what sdsandbox sends: newline-terminated JSON, numbers as numbers, a
comma as the decimal separator in a French or German locale), for pitwall's client.

    donkey_sim_server.py PORT SCENE JPEG FRAMES

It waits for one client, offers three scenes, expects SCENE to be loaded, sends FRAMES
telemetry messages (every other one with comma decimals, the center image JPEG), each after the
client's control for the one before, then waits for a reset_car, sends one more telemetry and
reads its control. Prints one JSON line: what the client sent.
"""
import base64
import json
import socket
import sys


def main():
    port, scene, jpeg_path, frames = int(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4])
    image = base64.b64encode(open(jpeg_path, "rb").read()).decode()
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", port))
    server.listen(1)
    print("listening", flush=True)
    conn, _ = server.accept()
    conn.settimeout(20)
    buffer = ""
    decoder = json.JSONDecoder()
    got = {"messages": [], "controls": []}

    def receive(kind):
        """The next message of `kind` (gym-donkeycar's clients write theirs back to back)."""
        nonlocal buffer
        while True:
            buffer = buffer.lstrip()
            while buffer:
                try:
                    message, end = decoder.raw_decode(buffer)
                except ValueError:
                    break
                buffer = buffer[end:].lstrip()
                got["messages"].append(message["msg_type"])
                if message["msg_type"] == kind:
                    return message
            chunk = conn.recv(65536)
            if not chunk:
                raise SystemExit(f"the client left while {kind} was awaited: {got}")
            buffer += chunk.decode()

    def send(text):
        conn.sendall((text + "\n").encode())

    def telemetry(i, comma):
        text = ('{"msg_type":"telemetry","steering_angle":-0.25,"throttle":0.3,"speed":1.5,'
                '"image":"%s","hit":"none","pos_x":%d,"pos_y":0.62,"pos_z":3.25,"time":%d,'
                '"cte":0.125,"activeNode":%d,"totalNodes":250}' % (image, i, i, i))
        if comma:
            for number in ["-0.25", "0.3", "1.5", "0.62", "3.25", "0.125"]:
                text = text.replace(":%s," % number, ":%s," % number.replace(".", ","))
                text = text.replace(":%s}" % number, ":%s}" % number.replace(".", ","))
        send(text)

    send('{"msg_type":"scene_selection_ready","loaded":"1"}')
    receive("get_scene_names")
    send('{"msg_type":"scene_names","scene_names":["generated_road","warehouse","%s"]}' % scene)
    got["scene"] = receive("load_scene")["scene_name"]
    send('{"msg_type":"car_loaded"}')
    for i in range(frames):
        telemetry(i, comma=i % 2 == 1)
        got["controls"].append(receive("control"))
    receive("reset_car")
    got["reset"] = True
    telemetry(frames, comma=True)
    got["controls"].append(receive("control"))
    conn.close()
    print(json.dumps(got), flush=True)


if __name__ == "__main__":
    main()
