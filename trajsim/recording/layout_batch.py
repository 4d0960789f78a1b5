"""A recording's layout sent as one record batch instead of one `log` call per blueprint part.

Rerun's blueprint API writes every view, container and property with its own `log` call
(~0.2 ms each: a 4-planner Panda layout makes ~180 of them, ~35 ms, more than the rest of
closing a file). `BatchedBlueprint` lets Rerun's own code walk the layout, as
`send_blueprint` does, but into a collector that keeps each call's components, and
then sends them all in one `send_record_batch` (Rerun splits it into one chunk per
blueprint entity itself): the same entities and components at the same `blueprint`
time, in one call. The collector reads an archetype's components as `rr.log` does, but
takes their names once per archetype class (Rerun builds a descriptor per component per
call: ~10 ms of a 3-planner layout's ~15 ms walk).
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from typing import Any

import attrs
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun._baseclasses import Archetype  # the base of Rerun's archetypes (not exported)

_TIMELINE = "blueprint"  # where Rerun's blueprint API logs (sequence 0)


def _one_row(values: pa.Array, offsets: dict[int, pa.Array]) -> pa.Array:
    """`values` as the single row (a list of its instances) of a component column; `offsets`
    keeps the offsets array of each length (most parts have one instance: one array for all)."""
    n = len(values)
    if n not in offsets:
        offsets[n] = pa.array([0, n], type=pa.int32())
    return pa.ListArray.from_arrays(offsets[n], values)


Tagged = tuple[str, str | None, str | None, pa.Array]
"""A component as the collector keeps it: (component, archetype, component type, values)."""


@functools.cache
def _component_fields(cls: type) -> tuple[tuple[str, str, str], ...]:
    """(field, component, archetype) of each component field of the archetype class `cls`.

    The names `Archetype.as_component_batches` builds for every instance (a
    `ComponentDescriptor` per component, the archetype's name from its module), taken once
    per class: ~180 blueprint parts spent ~10 ms making them.
    """
    archetype, short = cls.archetype(), cls.archetype_short_name()
    return tuple(
        (f.name, f"{short}:{f.name}", archetype) for f in attrs.fields(cls) if "component" in f.metadata
    )


def _components(part: Any) -> list[Tagged]:
    """What `rr.log` reads of one argument: an archetype's components, or a batch list's."""
    if isinstance(part, Archetype) and type(part).as_component_batches is Archetype.as_component_batches:
        found = []
        for name, component, archetype in _component_fields(type(part)):
            batch = getattr(part, name)
            if batch is not None:
                found.append((component, archetype, batch._COMPONENT_TYPE, batch.as_arrow_array()))
        return found
    batches = getattr(part, "as_component_batches", None)
    items = batches() if batches is not None else part if isinstance(part, Iterable) else []
    found = []
    for item in items:
        d = item.component_descriptor()
        found.append((d.component, d.archetype, d.component_type, item.as_arrow_array()))
    return found


class _Collector:
    """Stands in for the blueprint stream in Rerun's `_log_to_stream`: keeps what `log` is given."""

    def __init__(self) -> None:
        self.logged: dict[bool, dict[tuple[str, str], Tagged]] = {False: {}, True: {}}

    def log(self, path: str, entity: Any, *extra: Any, static: bool = False) -> None:
        """What `rr.log` does with its arguments (the first of a component in one call wins, a
        later call's replaces it, as a later row at the same time does), kept instead of sent."""
        path = "/" + str(path).lstrip("/")
        call: dict[tuple[str, str], Tagged] = {}
        for part in (entity, *extra):
            for tagged in _components(part):
                if tagged[3] is not None:
                    call.setdefault((path, tagged[0]), tagged)
        self.logged[static].update(call)

    def batch(self, static: bool) -> pa.RecordBatch | None:
        """The kept components as one row, a column each (`rerun:` metadata names entity and component)."""
        fields: list[pa.Field] = [] if static else [pa.field(_TIMELINE, pa.int64())]
        columns: list[pa.Array] = [] if static else [pa.array([0], type=pa.int64())]
        offsets: dict[int, pa.Array] = {}
        for (path, _), (component, archetype, component_type, values) in self.logged[static].items():
            column = _one_row(values, offsets)
            metadata = {b"rerun:entity_path": path, b"rerun:component": component}
            if archetype:
                metadata[b"rerun:archetype"] = archetype
            if component_type:
                metadata[b"rerun:component_type"] = component_type
            fields.append(pa.field(f"{path}:{component}", column.type, metadata=metadata))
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
