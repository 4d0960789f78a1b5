"""A recording's layout sent as one record batch instead of one `log` call per blueprint part.

Rerun's blueprint API writes every view, container and property with its own `log` call
(~0.2 ms each: a 4-planner Panda layout makes ~180 of them, ~35 ms, more than the rest of
closing a file). `BatchedBlueprint` lets Rerun's own code walk the layout, as
`send_blueprint` does, but into a collector that keeps each call's components, and
then sends them all in one `send_record_batch` (Rerun splits it into one chunk per
blueprint entity itself): the same entities and components at the same `blueprint`
time, in one call.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

_TIMELINE = "blueprint"  # where Rerun's blueprint API logs (sequence 0)


def _one_row(values: pa.Array, offsets: dict[int, pa.Array]) -> pa.Array:
    """`values` as the single row (a list of its instances) of a component column; `offsets`
    keeps the offsets array of each length (most parts have one instance: one array for all)."""
    n = len(values)
    if n not in offsets:
        offsets[n] = pa.array([0, n], type=pa.int32())
    return pa.ListArray.from_arrays(offsets[n], values)


class _Collector:
    """Stands in for the blueprint stream in Rerun's `_log_to_stream`: keeps what `log` is given."""

    def __init__(self) -> None:
        self.logged: dict[bool, dict[tuple[str, str], tuple[rr.ComponentDescriptor, pa.Array]]] = {
            False: {},
            True: {},
        }

    def log(self, path: str, entity: Any, *extra: Any, static: bool = False) -> None:
        """What `rr.log` does with its arguments (the first of a component in one call wins, a
        later call's replaces it, as a later row at the same time does), kept instead of sent."""
        components: list[Any] = []
        for part in (entity, *extra):
            batches = getattr(part, "as_component_batches", None)
            if batches is not None:
                components.extend(batches())
            elif isinstance(part, Iterable):
                components.extend(part)
        path = "/" + str(path).lstrip("/")
        call: dict[tuple[str, str], tuple[rr.ComponentDescriptor, pa.Array]] = {}
        for component in components:
            descriptor, values = component.component_descriptor(), component.as_arrow_array()
            if values is not None:
                call.setdefault((path, descriptor.component), (descriptor, values))
        self.logged[static].update(call)

    def batch(self, static: bool) -> pa.RecordBatch | None:
        """The kept components as one row, a column each (`rerun:` metadata names entity and component)."""
        fields: list[pa.Field] = [] if static else [pa.field(_TIMELINE, pa.int64())]
        columns: list[pa.Array] = [] if static else [pa.array([0], type=pa.int64())]
        offsets: dict[int, pa.Array] = {}
        for (path, _), (descriptor, values) in self.logged[static].items():
            column = _one_row(values, offsets)
            metadata = {b"rerun:entity_path": path, b"rerun:component": descriptor.component}
            if descriptor.archetype:
                metadata[b"rerun:archetype"] = descriptor.archetype
            if descriptor.component_type:
                metadata[b"rerun:component_type"] = descriptor.component_type
            fields.append(pa.field(f"{path}:{descriptor.component}", column.type, metadata=metadata))
            columns.append(column)
        if len(columns) == (0 if static else 1):
            return None
        return pa.RecordBatch.from_arrays(columns, schema=pa.schema(fields))


class BatchedBlueprint(rrb.Blueprint):
    """A `Blueprint` whose parts reach the stream in one record batch (plus one for static parts)."""

    def _log_to_stream(self, stream: rr.RecordingStream) -> None:
        # Rerun's private hook, which `send_blueprint` calls on the blueprint stream.
        collector = _Collector()
        super()._log_to_stream(collector)  # type: ignore[arg-type]
        temporal, static = collector.batch(static=False), collector.batch(static=True)
        if temporal is not None:
            rr.send_record_batch(temporal, recording=stream, index=_TIMELINE)
        if static is not None:
            rr.send_record_batch(static, recording=stream, index=None)
