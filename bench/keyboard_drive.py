#!/usr/bin/env python3
"""Drives pitwall's drive screen through tmux with the keyboard, as a person in a repeat-only
terminal would, and measures how well the keyboard steering can be controlled.

The driver is a script, the same for every run, so that keymaps (or pitwall builds) can be
compared on equal terms:

- It sees what a person sees on the gauges, no more: the car's lateral offset from the
  centerline, its speed and the executed steering, read from the session's `frames.csv` as
  pitwall records it (10 frames per second). It cannot see the road ahead.
- It decides once per frame where the steering should be (a PD law on the offset), and gets
  there with the keys: a tap when the steering is a little off, holding the key when it is far
  off, nothing when it is close. Speed: a tap of Up when no steering key is needed and the car
  is below the target (the speed cap keeps it from going over).
- Keys behave like a real keyboard in tmux: one key down at a time (auto-repeat repeats the last
  key pressed only), a press, then after the repeat delay (500 ms) auto-repeats every 33 ms
  until the key is let go. A tap is a press and nothing more.

It reports, from the recording: laps, collisions, edge excursions (frames entering off_edge),
the steering's frame-to-frame jitter (mean |delta steering|), mean |offset| and mean speed.

    python3 bench/keyboard_drive.py --pitwall target/release/pitwall --track technical \
        --mph 60 --laps 2 [--keymap FILE] [--json OUT]
"""

import argparse
import csv
import glob
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

REPEAT_DELAY_S = 0.5
REPEAT_INTERVAL_S = 0.033


class Keyboard:
    """One key down at a time, with the terminal's auto-repeat, sent through tmux."""

    def __init__(self, session):
        self.session = session
        self.down = None
        self.down_since = 0.0
        self.last_repeat = 0.0
        self.lock = threading.Lock()
        self.stop = False
        self.thread = threading.Thread(target=self._repeat, daemon=True)
        self.thread.start()

    def send(self, key):
        subprocess.run(["tmux", "send-keys", "-t", self.session, key], check=False)

    def tap(self, key):
        with self.lock:
            self.down = None
        self.send(key)

    def hold(self, key):
        with self.lock:
            if self.down == key:
                return
            self.down = key
            self.down_since = time.monotonic()
            self.last_repeat = self.down_since
        self.send(key)

    def release(self):
        with self.lock:
            self.down = None

    def _repeat(self):
        while not self.stop:
            time.sleep(0.005)
            with self.lock:
                key = self.down
                now = time.monotonic()
                due = (
                    key is not None
                    and now - self.down_since >= REPEAT_DELAY_S
                    and now - self.last_repeat >= REPEAT_INTERVAL_S
                )
                if due:
                    self.last_repeat = now
            if due:
                self.send(key)


def last_rows(path, after):
    """Rows of frames.csv after frame `after` (complete lines only)."""
    try:
        with open(path, newline="") as f:
            text = f.read()
    except OSError:
        return []
    lines = text.split("\n")
    if len(lines) < 2:
        return []
    header = lines[0].split(",")
    rows = []
    for line in lines[1:-1]:
        row = dict(zip(header, line.split(",")))
        if int(row["frame"]) > after:
            rows.append(row)
    return rows


def flag(v):
    return v == "true"


def metrics(rows, laps):
    steer = [float(r["steering"]) for r in rows]
    jitter = sum(abs(a - b) for a, b in zip(steer[1:], steer)) / max(1, len(steer) - 1)
    edges = sum(
        1 for a, b in zip(rows, rows[1:]) if flag(b["off_edge"]) and not flag(a["off_edge"])
    )
    return {
        "frames": len(rows),
        "laps": laps,
        "collisions": sum(1 for r in rows if flag(r["collision"])),
        "edge_excursions": edges,
        "steering_jitter": round(jitter, 4),
        "max_abs_steering": round(max((abs(s) for s in steer), default=0.0), 3),
        "mean_abs_offset_m": round(
            sum(abs(float(r["lateral_offset_m"])) for r in rows) / max(1, len(rows)), 3
        ),
        "mean_speed_mph": round(
            sum(float(r["speed_mph"]) for r in rows) / max(1, len(rows)), 1
        ),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pitwall", required=True)
    p.add_argument("--track", default="technical")
    p.add_argument("--mph", type=float, default=60.0)
    p.add_argument("--laps", type=int, default=2)
    p.add_argument("--keymap")
    p.add_argument("--limit-s", type=float, default=420.0)
    p.add_argument("--json")
    # The driver's law: steering wanted = gain * (offset + lead * offset rate) / v^2 in units
    # of full lock; tap when off by more than `tap_at`, hold when off by more than `hold_at`.
    p.add_argument("--omega", type=float, default=2.5)
    p.add_argument("--tap-at", type=float, default=0.02)
    p.add_argument("--hold-at", type=float, default=0.15)
    a = p.parse_args()

    work = tempfile.mkdtemp(prefix="pitwall-keys-")
    session = f"pitwall-keys-{os.getpid()}"
    cmd = [
        os.path.abspath(a.pitwall), "drive", "--track", a.track, "--max-speed", str(a.mph),
        "--workspace", os.path.join(work, "ws"),
    ]
    if a.keymap:
        cmd += ["--keymap", os.path.abspath(a.keymap)]
    subprocess.run(
        ["tmux", "new-session", "-d", "-s", session, "-x", "120", "-y", "36", " ".join(cmd)],
        check=True,
        env={k: v for k, v in os.environ.items() if k != "TMUX"},
    )
    keys = Keyboard(session)
    try:
        deadline = time.monotonic() + 30
        while "fps" not in subprocess.run(
            ["tmux", "capture-pane", "-p", "-t", session], capture_output=True, text=True
        ).stdout:
            if time.monotonic() > deadline:
                sys.exit("pitwall did not start")
            time.sleep(0.1)
        keys.send("r")
        frames_csv = None
        while frames_csv is None:
            found = glob.glob(os.path.join(work, "ws", "*", "frames.csv"))
            frames_csv = found[0] if found else None
            time.sleep(0.05)

        # Full lock is tan(25 deg) / 2.7 m of curvature: steering for lateral acceleration a at
        # speed v is a / (v^2 * 0.1727).
        omega, zeta = a.omega, 1.0
        rows, last, prev = [], -1, None
        start = time.monotonic()
        last_tap = 0.0
        while time.monotonic() - start < a.limit_s:
            new = last_rows(frames_csv, last)
            if not new:
                time.sleep(0.01)
                continue
            rows += new
            last = int(new[-1]["frame"])
            r = new[-1]
            laps = int(r["lap"] or 0)
            if laps >= a.laps:
                break
            t, off = float(r["t"]), float(r["lateral_offset_m"])
            v = max(float(r["speed_mph"]) * 0.44704, 3.0)
            rate = 0.0 if prev is None or t <= prev[0] else (off - prev[1]) / (t - prev[0])
            prev = (t, off)
            wanted = (omega * omega * off + 2 * zeta * omega * rate) / (v * v * 0.1727)
            wanted = max(-1.0, min(1.0, wanted))
            err = wanted - float(r["steering"])
            direction = "Right" if err > 0 else "Left"
            now = time.monotonic()
            if abs(err) > a.hold_at:
                keys.hold(direction)
            elif abs(err) > a.tap_at:
                if now - last_tap >= 0.09:
                    keys.tap(direction)
                    last_tap = now
            elif float(r["speed_mph"]) < a.mph - 3 and now - last_tap >= 0.09:
                keys.tap("Up")
                last_tap = now
            else:
                keys.release()
        keys.release()
        keys.send("r")
        time.sleep(1.0)
        result = metrics(rows, laps)
        result.update(
            track=a.track, mph=a.mph, keymap=a.keymap or "default", pitwall=a.pitwall,
            wall_s=round(time.monotonic() - start, 1),
        )
        print(json.dumps(result))
        if a.json:
            with open(a.json, "w") as f:
                json.dump(result, f, indent=1)
    finally:
        keys.stop = True
        keys.send("q")
        time.sleep(0.5)
        subprocess.run(["tmux", "kill-session", "-t", session], check=False)


if __name__ == "__main__":
    main()
