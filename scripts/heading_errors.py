#!/usr/bin/env python3
"""How far the estimate's heading is from the truth around the absolute searches, from a
simulated run's log (decision 0034): the error just after each accepted search, its change
between two (the relative search's drift), and the searches that turned it most.

    groundtrack sim --scenario outdoor --trips 1 --log r.mcap --log-images 0
    python3 scripts/heading_errors.py r.mcap

The true heading error of a repeat frame is the estimate's heading less the truth's, less
the same difference at the teaching frame nearest in true position (the taught path's own
drift). Needs Python's mcap and mcap-protobuf-support (as .ci/run installs); only a log of
`sim` holds the truth (`/truth/pose`).
"""

import json
import math
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def yaw(pose):
    q = pose.orientation
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def read(path):
    """Per frame: its mode, the estimate and the truth (x, y m, heading rad); the searches."""
    estimate, truth, frames, searches = {}, {}, {}, []
    decoders, factory = {}, DecoderFactory()
    with open(path, "rb") as f:
        topics = ["/pose", "/truth/pose", "/search/relative", "/search/absolute"]
        for schema, channel, message in make_reader(f).iter_messages(topics=topics):
            if channel.topic in ("/pose", "/truth/pose"):
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                p = decoders[channel.id](message.data).pose
                into = estimate if channel.topic == "/pose" else truth
                into[message.log_time] = (p.position.x, p.position.y, yaw(p))
            elif channel.topic == "/search/relative":
                d = json.loads(message.data)
                frames[d["seq"]] = (message.log_time, d["mode"])
            else:
                searches.append(json.loads(message.data))
    return estimate, truth, frames, searches


def percentiles(values, name):
    v = sorted(abs(x) for x in values)
    if not v:
        return f"{name}: none"
    at = lambda q: v[min(len(v) - 1, int(q * len(v)))]
    return f"{name}: {len(v)}, median {at(0.5):.3f}°, 90th {at(0.9):.3f}°, 99th {at(0.99):.3f}°, max {v[-1]:.3f}°"


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: heading_errors.py LOG.mcap")
    estimate, truth, frames, searches = read(sys.argv[1])
    if not truth:
        sys.exit(f"{sys.argv[1]}: no /truth/pose (only a log of `sim` has the truth)")
    # The taught frames by true position, on a 1 cm grid.
    grid = {}
    for seq, (t, mode) in frames.items():
        if mode == "Recording" and t in truth:
            x, y, _ = truth[t]
            grid.setdefault((int(x // 0.01), int(y // 0.01)), []).append(t)

    def heading_error(seq):
        t = frames[seq][0]
        x, y, th = truth[t]
        gx, gy = int(x // 0.01), int(y // 0.01)
        near = [n for i in (-1, 0, 1) for j in (-1, 0, 1) for n in grid.get((gx + i, gy + j), ())]
        if not near:
            return None
        n = min(near, key=lambda n: (truth[n][0] - x) ** 2 + (truth[n][1] - y) ** 2)
        e = (estimate[t][2] - th) - (estimate[n][2] - truth[n][2])
        return math.degrees((e + math.pi) % (2 * math.pi) - math.pi)

    applied = [s for s in searches if s["applied"] and s["seq"] in frames and s["seq"] - 1 in frames]
    after = {s["seq"]: heading_error(s["seq"]) for s in applied}
    before = {s["seq"]: heading_error(s["seq"] - 1) for s in applied}
    known = [s for s in applied if after[s["seq"]] is not None]
    print(percentiles([after[s["seq"]] for s in known if s.get("left_out") is None],
                      "after a search of four quadrants"))
    print(percentiles([after[s["seq"]] for s in known if s.get("left_out") is not None],
                      "after a search of three"))
    drift = [before[b["seq"]] - after[a["seq"]] for a, b in zip(known, known[1:])
             if before[b["seq"]] is not None and b["seq"] - a["seq"] < 40]
    if drift:
        rms = math.sqrt(sum(d * d for d in drift) / len(drift))
        print(percentiles(drift, "change between two searches") + f", rms {rms:.4f}°")
    beyond = sum(1 for s in known if abs(after[s["seq"]]) > 1.0)
    print(f"beyond 1° after a search: {beyond} of {len(known)}")
    worst = sorted(known, key=lambda s: -abs(after[s["seq"]]))[:5]
    for s in worst:
        turned = math.degrees(s["after"][2] - s["before"][2])
        print(f"frame {s['seq']}, image {s['image_index']}: turned {turned:+.3f}°, "
              f"{after[s['seq']]:+.3f}° from the truth after")


if __name__ == "__main__":
    main()
