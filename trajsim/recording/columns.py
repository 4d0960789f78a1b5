"""Columns for Rerun's `send_columns`, built straight from numpy arrays, and the recording's timeline.

Rerun's archetype helpers (`Scalars.columns`, `Transform3D.columns`) copy the
data twice and cost ~0.4 ms of Python per call; at 1 kHz over a run that is
more than sending. These build the same Arrow layout once, zero-copy where the
array already is contiguous in the right type.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr

TIMELINE = "sim_time"
"""The one timeline of a trajsim recording (simulated time, s)."""


def time_column(t: np.ndarray) -> rr.TimeColumn:
    """The `sim_time` index for samples at times `t` (s), rounded to the nanosecond.

    Rounded here because Rerun truncates float seconds (3e-3 s becomes 2999999 ns).
    """
    nanos = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=nanos.astype("timedelta64[ns]"))


class TimeIndex:
    """`time_column`s built once per distinct times array: a planner's series mostly share the log's times.

    Building the column (rounding, casting) costs more than sending a small
    series, and every joint series of a run would build the same one.
    """

    def __init__(self) -> None:
        self._built: list[tuple[np.ndarray, rr.TimeColumn]] = []

    def __call__(self, t: np.ndarray) -> list[rr.TimeColumn]:
        """The `indexes` argument of `send_columns` for samples at times `t` (s)."""
        t = np.asarray(t, dtype=float)
        for times, column in self._built:
            if t is times or (t.shape == times.shape and np.array_equal(t, times)):
                return [column]
        column = time_column(t)
        self._built.append((t, column))
        return [column]


class _Batch:
    """A ready Arrow array as a Rerun component batch (its `ComponentBatchLike` protocol)."""

    def __init__(self, array: pa.Array) -> None:
        self._array = array

    def as_arrow_array(self) -> pa.Array:
        return self._array


def scalars_column(values: np.ndarray) -> list[rr.ComponentColumn]:
    """`Scalars` rows from `values` (T,) or (T, n): row k holds the n instances `values[k]`.

    The same column `rr.Scalars.columns` builds, without its two full copies of
    the data (`flatten` in its Float64 encoding): Arrow takes a contiguous
    float64 array as it is, and at 1 kHz over a run those copies cost more than
    sending.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim not in (1, 2):
        raise ValueError(f"`values` must be (T,) or (T, n), got shape {values.shape}")
    rows, n = values.shape[0], (values.shape[1] if values.ndim == 2 else 1)
    flat = pa.array(np.ascontiguousarray(values).reshape(-1), type=pa.float64())
    offsets = np.arange(0, rows * n + 1, n, dtype=np.int32) if n else np.zeros(rows + 1, dtype=np.int32)
    return [rr.ComponentColumn(rr.Scalars.descriptor_scalars(), _Batch(flat), offsets=offsets)]


def vectors_column(descriptor: rr.ComponentDescriptor, values: np.ndarray) -> rr.ComponentColumn:
    """One float32 n-vector per row (Rerun's `Vec3D` / `Quaternion` layout) from `values` (T, n).

    Built directly, as `scalars_column` is: `Transform3D.columns` costs ~0.4 ms of
    Python per body and planner, more than the data.
    """
    n = values.shape[1]
    flat = pa.array(np.ascontiguousarray(values, dtype=np.float32).reshape(-1), type=pa.float32())
    kind = pa.list_(pa.field("item", pa.float32(), nullable=False), n)
    array = pa.FixedSizeListArray.from_arrays(flat, type=kind)
    return rr.ComponentColumn(
        descriptor, _Batch(array), offsets=np.arange(values.shape[0] + 1, dtype=np.int32)
    )


_SCALARS = rr.Scalars.descriptor_scalars()


def _field(entity: str, descriptor: rr.ComponentDescriptor, kind: pa.DataType) -> pa.Field:
    """A record-batch column of `entity`'s component `descriptor`, named and tagged as Rerun reads it."""
    metadata = {b"rerun:entity_path": entity, b"rerun:component": descriptor.component}
    if descriptor.archetype:
        metadata[b"rerun:archetype"] = descriptor.archetype
    if descriptor.component_type:
        metadata[b"rerun:component_type"] = descriptor.component_type
    return pa.field(f"{entity}:{descriptor.component}", kind, metadata=metadata)


def send_scalars(rec: rr.RecordingStream, t: np.ndarray, entities: dict[str, np.ndarray]) -> None:
    """`Scalars` of many entities at the same times `t` (s), in one `send_record_batch`: row k of
    entity e holds the n instances `entities[e][k]` ((T, n) or (T,)).

    One call, however many entities: Rerun splits the batch into one chunk per entity
    itself, while a `send_columns` per entity costs >= 0.1 ms of Python each, and a
    trajsim recording has an entity per (planner, quantity, joint).
    """
    if not entities:
        return
    nanos = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    rows = nanos.shape[0]
    fields = [pa.field(TIMELINE, pa.duration("ns"))]
    columns: list[pa.Array] = [pa.array(nanos.astype("timedelta64[ns]"), type=pa.duration("ns"))]
    offsets: dict[int, pa.Array] = {}
    for entity, values in entities.items():
        values = np.asarray(values, dtype=np.float64)
        n = values.shape[1] if values.ndim == 2 else 1
        if values.shape[0] != rows:
            raise ValueError(f"`{entity}` has {values.shape[0]} rows, the times {rows}")
        if n not in offsets:
            offsets[n] = pa.array(np.arange(0, rows * n + 1, n, dtype=np.int32))
        flat = pa.array(np.ascontiguousarray(values).reshape(-1), type=pa.float64())
        column = pa.ListArray.from_arrays(offsets[n], flat)
        fields.append(_field(entity, _SCALARS, column.type))
        columns.append(column)
    rec.send_record_batch(pa.RecordBatch.from_arrays(columns, schema=pa.schema(fields)), index=TIMELINE)


def send_static(rec: rr.RecordingStream, entities: dict[str, rr.AsComponents]) -> None:
    """Static archetypes of many entities (a series' style) in one `send_record_batch`: one
    `rec.log` each costs ~0.15 ms, and every joint series entity has its style."""
    fields: list[pa.Field] = []
    columns: list[pa.Array] = []
    for entity, archetype in entities.items():
        for descriptor, column in _one_row_batches(archetype):
            fields.append(_field(entity, descriptor, column.type))
            columns.append(column)
    if columns:
        rec.send_record_batch(pa.RecordBatch.from_arrays(columns, schema=pa.schema(fields)), index=None)


_ROWS: dict[int, tuple[rr.AsComponents, list[tuple[rr.ComponentDescriptor, pa.Array]]]] = {}


def _one_row_batches(archetype: rr.AsComponents) -> list[tuple[rr.ComponentDescriptor, pa.Array]]:
    """(descriptor, one-row list column) of each component of `archetype`, built once per object."""
    key = id(archetype)
    cached = _ROWS.get(key)
    if cached is not None and cached[0] is archetype:
        return cached[1]
    if len(_ROWS) > 1024:  # styles are few (cached by `series.series_style`): a bound, not an eviction policy
        _ROWS.clear()
    built = []
    for batch in archetype.as_component_batches():
        values = batch.as_arrow_array()
        offsets = pa.array(np.array([0, len(values)], dtype=np.int32))
        built.append((batch.component_descriptor(), pa.ListArray.from_arrays(offsets, values)))
    _ROWS[key] = (archetype, built)
    return built
