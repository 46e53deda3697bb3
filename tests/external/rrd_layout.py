"""What a Rerun recording holds, read with Rerun's own reader (rerun-sdk 0.36.3), as JSON.

usage: rrd_layout.py RUN.rrd

Prints {"entities": {path: {"timelines": [...], "static": bool, "components": [...]}},
"views": [display names of the views of the last blueprint], "start_time": ns or null,
"blueprints": number of blueprint stores}.
"""
import json
import sys

import pyarrow as pa
from rerun.experimental import RrdReader


def main():
    r = RrdReader(sys.argv[1])
    rec = r.recordings()[0]
    entities = {}
    start = None
    for c in r.stream(store=rec):
        e = entities.setdefault(c.entity_path, {"timelines": set(), "static": False, "components": set()})
        e["timelines"].update(c.timeline_names)
        e["static"] |= c.is_static
        rb = c.to_record_batch()
        for f in rb.schema:
            md = {k.decode(): v.decode() for k, v in (f.metadata or {}).items()}
            comp = md.get("rerun:component") or md.get("rerun.component")
            if comp:
                e["components"].add(comp)
            if comp and "start_time" in comp and start is None:
                col = rb.column(f.name)
                v = col[0].as_py()
                start = v[0] if isinstance(v, list) else v
            if comp == "Transform3D:scale":
                e["scale"] = rb.column(f.name)[0].as_py()
    views = []
    bps = r.blueprints()
    if bps:
        for c in r.stream(store=bps[-1]):
            rb = c.to_record_batch()
            for f in rb.schema:
                md = {k.decode(): v.decode() for k, v in (f.metadata or {}).items()}
                comp = md.get("rerun:component") or md.get("rerun.component") or ""
                if comp == "ViewBlueprint:display_name":
                    for v in rb.column(f.name).to_pylist():
                        views.extend(v if isinstance(v, list) else [v])
    out = {
        "entities": {
            k: {"timelines": sorted(v["timelines"]), "static": v["static"], "components": sorted(v["components"]),
                **({"scale": v["scale"]} if "scale" in v else {})}
            for k, v in sorted(entities.items())
        },
        "views": views,
        "start_time": start,
        "blueprints": len(bps),
    }
    print(json.dumps(out, default=str))


if __name__ == "__main__":
    main()
