"""Reads a twin MCAP log with the independent `mcap` reader (PyPI `mcap`).

Usage: mcap_check.py LOG.mcap DT_S  -> prints one JSON object: the header
profile, per channel its schema, encodings, message count, whether its
sequences run 0, 1, ... and log times are t_k = k dt, and whether messages
decode with their schema (JSON Schema fields; protobuf decoded by Google's
`protobuf` runtime from the FileDescriptorSet, no undeclared fields, and `step`
equal to the sequence);
the summary's counts; attachments and metadata. A log cut short is read
with the non-seeking reader up to the first record that does not parse.
"""

import json
import os
import sys

from mcap.reader import NonSeekingReader, make_reader

from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory  # noqa: E402
from google.protobuf.unknown_fields import UnknownFieldSet  # noqa: E402

path, dt = sys.argv[1], float(sys.argv[2])
out = {"channels": {}, "attachments": [], "metadata": {}, "stopped": None}


classes = {}


def message_class(schema):
    """The message class of a protobuf schema, built by Google's protobuf
    runtime from the FileDescriptorSet the MCAP schema record holds."""
    if schema.id not in classes:
        files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        pool = descriptor_pool.DescriptorPool()
        for f in files.file:
            pool.Add(f)
        classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return classes[schema.id]


def unknown_fields(msg):
    """How many fields of a decoded message (nested ones too) its schema does not declare."""
    n = len(UnknownFieldSet(msg))
    for field, value in msg.ListFields():
        if field.type == field.TYPE_MESSAGE:
            for m in value if field.is_repeated else [value]:
                n += unknown_fields(m)
    return n


def check_protobuf(schema, data, sequence, problems, topic):
    try:
        msg = message_class(schema).FromString(data)
    except Exception as e:
        problems.append(f"{topic}: {e}")
        return None
    if unknown_fields(msg):
        problems.append(f"{topic}: fields the schema does not declare in message {sequence}")
    body = json_format.MessageToDict(msg, preserving_proto_field_name=True)
    has_step = "step" in msg.DESCRIPTOR.fields_by_name
    if has_step and int(body.get("step", 0)) != sequence:  # proto3 leaves out 0
        problems.append(f"{topic}: step {body.get('step', 0)} in message {sequence}")
    return body


def check_fields(schema, message, problems, topic):
    props = schema.get("properties", {})
    for key in message:
        if key not in props:
            problems.append(f"{topic}: field {key!r} is not in the schema")
    for key in schema.get("required", []):
        if key not in message:
            problems.append(f"{topic}: required field {key!r} is missing")


problems = []
with open(path, "rb") as f:
    try:
        reader = make_reader(f)
        summary = reader.get_summary()
        out["profile"] = reader.get_header().profile
        out["stats"] = {
            summary.channels[c].topic: n
            for c, n in summary.statistics.channel_message_counts.items()
        }
        messages = reader.iter_messages()
    except Exception as e:  # a log cut short has no summary
        f.seek(0)
        out["summary_error"] = str(e)
        reader = NonSeekingReader(f)
        # In file order: sorting by log time would read the whole file first.
        messages = reader.iter_messages(log_time_order=False)
    try:
        for schema, channel, message in messages:
            c = out["channels"].setdefault(
                channel.topic,
                {
                    "schema": schema.name,
                    "schema_encoding": schema.encoding,
                    "message_encoding": channel.message_encoding,
                    "count": 0,
                    "in_order": True,
                },
            )
            if c["count"] < 3 or c["count"] % 97 == 0:
                if schema.encoding == "protobuf":
                    body = check_protobuf(schema, message.data, message.sequence, problems, channel.topic)
                    if channel.topic == "/twin/poses/true" and body is not None:
                        out["robots"] = len(body.get("poses", []))
                    if channel.topic == "/twin/commands" and body is not None:
                        out["safe_entries"] = len(body.get("safe", []))
                else:
                    body = json.loads(message.data)
                    check_fields(json.loads(schema.data), body, problems, channel.topic)
            step_channel = channel.topic not in (
                "/twin/run", "/twin/arena", "/twin/summary", "/twin/checks/events")
            if step_channel and (
                message.sequence != c["count"]
                or message.log_time != round(message.sequence * dt * 1e9)
            ):
                c["in_order"] = False
            c["count"] += 1
    except Exception as e:
        out["stopped"] = f"{type(e).__name__}: {e}"
    if out["stopped"] is None and "summary_error" not in out:
        out["attachments"] = [
            {"name": a.name, "media_type": a.media_type, "data": a.data.decode()}
            for a in reader.iter_attachments()
        ]
        out["metadata"] = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
out["problems"] = problems[:20]
print(json.dumps(out))
