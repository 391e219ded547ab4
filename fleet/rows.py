"""Model instances from hand-written SQL, for the agents' report path only.

A report costs a few cheap statements, but building them through the ORM cost
several times more than running them (bench/: 2.1 ms of 3 ms per report was
query compilation). Here the SQL is written once per model and the rows turn into
ordinary instances with the ORM's own converters, so the code that follows
(rules, directives, live state) sees the same objects as everywhere else.
"""

import contextlib
import threading
from collections.abc import Callable, Iterator, Sequence
from datetime import UTC, datetime
from typing import Any, Generic, TypeVar

from django.db import DEFAULT_DB_ALIAS, connection, connections
from django.db.backends.base.base import BaseDatabaseWrapper
from django.db.models import Model
from django.db.models.expressions import Col

M = TypeVar("M", bound=Model)
Converters = list[tuple[int, Col, list[Callable[..., Any]]]]


class Rows(Generic[M]):
    """Every concrete column of a model: to select them, and to build instances from them."""

    def __init__(self, model: type[M]) -> None:
        self.model = model
        self.table = model._meta.db_table
        self.fields = list(model._meta.concrete_fields)
        self.attnames = [f.attname for f in self.fields]
        # A concrete field always has a column (only a relation's reverse side has none).
        self.columns_ = [str(f.column) for f in self.fields]
        self._converters: Converters | None = None
        self._pk_index = self.attnames.index(model._meta.pk.attname)
        self._kept: dict[object, tuple[tuple[object, ...], M]] = {}

    def columns(self, alias: str) -> str:
        return ", ".join(f"{alias}.{connection.ops.quote_name(column)}" for column in self.columns_)

    def instance(self, values: Sequence[object]) -> M:
        """An instance as the ORM would have loaded it (JSON parsed, times aware, booleans)."""
        db = default_db()
        converted = list(values)
        for index, expression, converters in self._converters_now():
            value = converted[index]
            for convert in converters:
                value = convert(value, expression, db)
            converted[index] = value
        return self.model.from_db(DEFAULT_DB_ALIAS, self.attnames, converted)

    def kept_instance(self, values: Sequence[object]) -> M:
        """As instance(), but the same instance again while its row reads the same: for a
        row the report path only reads (a vehicle's farm), which would otherwise be built
        again for every report. The caller must not change it."""
        row = tuple(values)
        kept = self._kept.get(row[self._pk_index])
        if kept is not None and kept[0] == row:
            return kept[1]
        made = self.instance(row)
        self._kept[row[self._pk_index]] = (row, made)
        return made

    def _converters_now(self) -> Converters:
        """(column index, expression, converters) of the columns that have converters."""
        if self._converters is None:
            found: Converters = []
            for index, field in enumerate(self.fields):
                expression = Col(self.table, field)
                converters = connection.ops.get_db_converters(
                    expression
                ) + expression.get_db_converters(connection)
                if converters:
                    found.append((index, expression, converters))
            self._converters = found
        return self._converters

    def first(self, sql: str, params: Sequence[Any]) -> M | None:
        row = hot(sql, params, fetch=True)
        return None if row is None else self.instance(row)


_thread = threading.local()


def default_db() -> BaseDatabaseWrapper:
    """This thread's default database connection (Django's wrapper), looked up once per
    thread: every lookup through django.db.connection goes through asgiref's Local,
    which cost 8-13 % of a report (py-spy, BENCHMARKS.md)."""
    db: BaseDatabaseWrapper | None = getattr(_thread, "db", None)
    if db is None:
        db = _thread.db = connections[DEFAULT_DB_ALIAS]
    return db


@contextlib.contextmanager
def lent(db: BaseDatabaseWrapper) -> Iterator[None]:
    """`db` is this thread's default connection for a while (a test's, lent to a writer
    thread the way Django's live server thread borrows it)."""
    before = getattr(_thread, "db", None)
    _thread.db = db
    try:
        yield
    finally:
        _thread.db = before


def time_adapter(db: BaseDatabaseWrapper) -> Callable[[datetime | None], object]:
    """How a time goes to this database's driver, as Django's adapt_datetimefield_value
    would send it. With SQLite and the UTC connection Django's every report spent a
    tenth of a batch's time there (its settings looked up again for each sample)."""
    adapt = db.ops.adapt_datetimefield_value
    if db.vendor != "sqlite" or db.timezone_name != "UTC":
        return adapt

    def sqlite_utc(value: datetime | None) -> object:
        # What Django stores for an aware time: the naive UTC time as text, which is
        # the ISO text without its "+00:00" (a third cheaper than making it naive).
        return (
            value.isoformat(" ")[:-6] if value is not None and value.tzinfo is UTC else adapt(value)
        )

    return sqlite_utc


_DRIVER_SQL: dict[tuple[str, str], str] = {}


def hot(sql: str, params: Any, *, fetch: bool = False, many: bool = False) -> Any:
    """A statement of the report path on the driver's own cursor, its errors still
    Django's (DatabaseError). Django's cursor wrapper (the %s to ? rewrite of every
    SQLite statement, the debug hooks) cost as much as SQLite's own work here. The
    SQL must hold no literal %.

    PostgreSQL: a prepared statement with its values bound by the server. Django's
    own cursors bind on the client and send the whole text every time, so the server
    parsed and planned each statement of each report again: 1.1 ms of its CPU per
    report, 0.4 ms prepared (bench/, two server processes). Prepared after a few
    runs on a connection (prepare_threshold, fleet/settings.py)."""
    db = default_db()
    text = _DRIVER_SQL.get((db.vendor, sql))
    if text is None:
        text = sql.replace("%s", "?") if db.vendor == "sqlite" else sql
        _DRIVER_SQL[(db.vendor, sql)] = text
    db.ensure_connection()
    postgresql = db.vendor == "postgresql"
    with db.wrap_database_errors:
        cursor = _server_bound_cursor(db.connection) if postgresql else db.connection.cursor()
        try:
            if many:
                cursor.executemany(text, params)
                return None
            cursor.execute(text, params)
            return cursor.fetchone() if fetch else None
        finally:
            cursor.close()


def _server_bound_cursor(raw: Any) -> Any:
    import psycopg  # only with PostgreSQL; SQLite installs need no psycopg

    return psycopg.Cursor(raw)
