"""Independent check of an EC Studio recording with the PyPI `mcap` reader.

Prints JSON: messages per topic, the schema name and encoding per topic, the number of chunks
and whether the summary/footer were found. Exits non-zero when the file cannot be read.
"""
import json
import sys

from mcap.reader import make_reader


def main(path: str) -> None:
    counts: dict[str, int] = {}
    schemas: dict[str, list[str]] = {}
    first_pose = None
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = [schema.name, schema.encoding, channel.message_encoding]
            if channel.topic == "/ee_pose" and first_pose is None:
                first_pose = json.loads(message.data)
    print(json.dumps({
        "counts": counts,
        "schemas": schemas,
        "chunks": len(summary.chunk_indexes) if summary else None,
        "has_summary": summary is not None,
        "first_pose": first_pose,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
