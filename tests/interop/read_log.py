"""Reads a groundtrack MCAP log with readers groundtrack did not write (the `mcap` and
`mcap-protobuf-support` packages) and prints what it found as one JSON object: the topics
with their schema names and encodings, the first /camera/image decoded as a
foxglove.RawImage, and the /pose of a chosen frame decoded as a foxglove.PoseInFrame."""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path, pose_index):
    out = {"topics": {}, "image": None, "pose": None, "poses": 0}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            count = summary.statistics.channel_message_counts.get(channel.id, 0)
            out["topics"][channel.topic] = [schema.name, schema.encoding, channel.message_encoding, count]
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=["/camera/image", "/pose"]
        ):
            if channel.topic == "/camera/image" and out["image"] is None:
                out["image"] = {
                    "type": type(decoded).DESCRIPTOR.full_name,
                    "width": decoded.width,
                    "height": decoded.height,
                    "encoding": decoded.encoding,
                    "step": decoded.step,
                    "bytes": len(decoded.data),
                    "sum": sum(decoded.data),
                }
            if channel.topic == "/pose":
                if out["poses"] == pose_index:
                    p = decoded.pose
                    out["pose"] = {
                        "type": type(decoded).DESCRIPTOR.full_name,
                        "frame_id": decoded.frame_id,
                        "stamp_ns": decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos,
                        "x": p.position.x,
                        "y": p.position.y,
                        "qz": p.orientation.z,
                        "qw": p.orientation.w,
                    }
                out["poses"] += 1
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
