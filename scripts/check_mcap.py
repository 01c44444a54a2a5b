#!/usr/bin/env python3
"""Read an MCAP file back with the Python `mcap` library and check it: the summary section
(schemas, channels, per-channel message counts), every message read in order, decoded as
JSON and checked against its channel's JSON Schema (types of the declared fields, no field the
schema does not declare, arrays' item counts). Prints one JSON object:

  {"ok": true, "messages": N, "channels": {TOPIC: {"schema": NAME, "schema_encoding": ...,
   "message_encoding": ..., "fields": [the schema's top-level fields], "count": N,
   "counted": N}}, "errors": [...]}

and exits 0 when there is no error, 1 otherwise.

    VENV/bin/python scripts/check_mcap.py FILE.mcap      (VENV: scripts/make-viz-venv.sh)
"""
import json
import sys

from mcap.reader import make_reader

_TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}


def _type_ok(value, t):
    if t == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if t == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, _TYPES[t])


def check(value, schema, path, errors):
    """A JSON Schema subset: type (or list of types), properties, items, enum, min/maxItems,
    minimum/maximum. Objects may not carry undeclared properties when properties are given."""
    if len(errors) > 20:
        return
    t = schema.get("type")
    if t is not None:
        types = t if isinstance(t, list) else [t]
        if not any(_type_ok(value, x) for x in types):
            errors.append("%s: %r is not %s" % (path, value if not isinstance(value, str)
                                                else value[:40], t))
            return
    if "enum" in schema and value not in schema["enum"]:
        errors.append("%s: %r not in %r" % (path, value, schema["enum"]))
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append("%s: %r below %r" % (path, value, schema["minimum"]))
        if "maximum" in schema and value > schema["maximum"]:
            errors.append("%s: %r above %r" % (path, value, schema["maximum"]))
    if isinstance(value, dict) and "properties" in schema:
        props = schema["properties"]
        for k, v in value.items():
            if k not in props:
                errors.append("%s: field %r is not in the schema" % (path, k))
            else:
                check(v, props[k], path + "." + k, errors)
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append("%s: %d items < %d" % (path, len(value), schema["minItems"]))
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append("%s: %d items > %d" % (path, len(value), schema["maxItems"]))
        if "items" in schema:
            for i, v in enumerate(value):
                check(v, schema["items"], "%s[%d]" % (path, i), errors)


def main():
    if len(sys.argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    errors = []
    out = {"channels": {}, "messages": 0}
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            print(json.dumps({"ok": False, "errors": ["no summary section or statistics"]}))
            return 1
        by_id = {}
        for cid, ch in summary.channels.items():
            sc = summary.schemas.get(ch.schema_id)
            if sc is None:
                errors.append("%s: schema %d missing" % (ch.topic, ch.schema_id))
                continue
            by_id[cid] = (ch, sc, json.loads(sc.data))
            out["channels"][ch.topic] = {
                "schema": sc.name, "schema_encoding": sc.encoding,
                "message_encoding": ch.message_encoding,
                "fields": sorted(json.loads(sc.data).get("properties", {})),
                "count": summary.statistics.channel_message_counts.get(cid, 0), "counted": 0}
        last = None
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            entry = out["channels"][channel.topic]
            entry["counted"] += 1
            out["messages"] += 1
            if last is not None and message.log_time < last.get(channel.id, 0):
                errors.append("%s: log times out of order" % channel.topic)
            last = last or {}
            last[channel.id] = message.log_time
            try:
                value = json.loads(message.data)
            except ValueError as e:
                errors.append("%s: not JSON: %s" % (channel.topic, e))
                continue
            check(value, by_id[channel.id][2], channel.topic, errors)
        for topic, e in out["channels"].items():
            if e["count"] != e["counted"]:
                errors.append("%s: the statistics say %d messages, %d were read"
                              % (topic, e["count"], e["counted"]))
    out["errors"] = errors
    out["ok"] = not errors
    print(json.dumps(out, indent=1))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
