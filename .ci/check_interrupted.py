"""Reads a recording with the official Rerun SDK and checks it ends with the 'interrupted at step N' event."""
import sys
import rerun as rr

texts = []
for chunk in rr.experimental.RrdReader(sys.argv[1]).stream().to_chunks():
    if str(chunk.entity_path) != "/log":
        continue
    batch = chunk.to_record_batch()
    for field in batch.schema:
        if "TextLog:text" in field.name or (field.metadata or {}).get(b"rerun:component", b"").decode() == "TextLog:text":
            for row in batch.column(field.name).to_pylist():
                texts.extend(row if isinstance(row, list) else [row])
hits = [t for t in texts if t and "interrupted at step" in t]
if not hits:
    sys.exit(f"{sys.argv[1]}: no 'interrupted at step' event among {len(texts)} log lines")
print(f"{sys.argv[1]}: holds the event '{hits[-1]}'")
