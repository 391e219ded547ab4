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
from typing import Any, Generic, TypeVar

from django.db import DEFAULT_DB_ALIAS, connection, connections
from django.db.backends.base.base import BaseDatabaseWrapper
from django.db.models import Model
from django.db.models.expressions import Col

M = TypeVar("M", bound=Model)
Converters = list[tuple[Col, list[Callable[..., Any]]]]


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

    def columns(self, alias: str) -> str:
        return ", ".join(f"{alias}.{connection.ops.quote_name(column)}" for column in self.columns_)

    def instance(self, values: Sequence[object]) -> M:
        """An instance as the ORM would have loaded it (JSON parsed, times aware, booleans)."""
        db = default_db()
        converted: list[object] = []
        for (expression, converters), value in zip(self._converters_now(), values, strict=True):
            for convert in converters:
                value = convert(value, expression, db)
            converted.append(value)
        return self.model.from_db(DEFAULT_DB_ALIAS, self.attnames, converted)

    def _converters_now(self) -> Converters:
        if self._converters is None:
            pairs: Converters = []
            for field in self.fields:
                expression = Col(self.table, field)
                pairs.append(
                    (
                        expression,
                        connection.ops.get_db_converters(expression)
                        + expression.get_db_converters(connection),
                    )
                )
            self._converters = pairs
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


_DRIVER_SQL: dict[tuple[str, str], str] = {}


def hot(sql: str, params: Any, *, fetch: bool = False, many: bool = False) -> Any:
    """A statement of the report path on the driver's own cursor, its errors still
    Django's (DatabaseError). Django's cursor wrapper (the %s to ? rewrite of every
    SQLite statement, the debug hooks) cost as much as SQLite's own work here. The
    SQL must hold no literal %."""
    db = default_db()
    text = _DRIVER_SQL.get((db.vendor, sql))
    if text is None:
        text = sql.replace("%s", "?") if db.vendor == "sqlite" else sql
        _DRIVER_SQL[(db.vendor, sql)] = text
    db.ensure_connection()
    with db.wrap_database_errors:
        cursor = db.connection.cursor()
        try:
            if many:
                cursor.executemany(text, params)
                return None
            cursor.execute(text, params)
            return cursor.fetchone() if fetch else None
        finally:
            cursor.close()
