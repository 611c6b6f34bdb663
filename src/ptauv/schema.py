"""File schemas derived from the block declarations: one pydantic model per block class (its
fields' types, defaults and ranges from :mod:`ptauv.blocks`), the strict base every file model
uses, and the messages that name the field as written in the file."""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, create_model

from .blocks import Option, Param, ParameterError, fields_of

REGISTRY_TABLES: tuple[str, ...] = ("vehicle", "disturbance", "reference", "controller",
                                    "observer")
"""Scenario tables whose block is chosen by ``kind`` from a registry."""


# ---------------------------------------------------------------------------------------------
# the schema, derived from the blocks
# ---------------------------------------------------------------------------------------------
class Strict(BaseModel):
    """The base of every file model: unknown keys are refused, values are frozen, and types are
    what the docs say (strict: no boolean where a number is meant, no string or number where a
    boolean is, an integer where an integer is; an integer is accepted for a real number)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def _param_type(spec: Param) -> tuple[Any, Any]:
    desc = spec.doc + (f" [{spec.unit_text()}]" if spec.unit_text() else "")
    num: Any = int if spec.integer else float
    inf = {} if spec.integer else {"allow_inf_nan": False}
    elem = Annotated[num, Field(**inf, **spec.bounds())]
    scalar: Any = Annotated[num, Field(**inf, description=desc, **spec.bounds())]
    default = spec.default
    if isinstance(default, tuple):
        default = list(default)
    elif spec.integer and default is not None:
        default = int(default)
    matrix = spec.matrix or (isinstance(default, list) and bool(default)
                             and isinstance(default[0], tuple))
    if matrix:  # a gain matrix (rows of values): its block checks the shape
        default = None if default is None else [list(row) for row in default]
        typ: Any = Annotated[list[Annotated[list[elem], Field(min_length=1)]],
                             Field(min_length=1, description=desc)]
    elif spec.dof:  # one per DOF of the vehicle: the scenario checks the length
        typ = Annotated[list[elem], Field(min_length=1, description=desc)]
        if spec.scalar_ok:
            typ = typ | scalar
    elif spec.size is None:
        typ = scalar
    else:
        typ = Annotated[list[elem], Field(min_length=spec.size, max_length=spec.size,
                                          description=desc)]
    if spec.optional:
        typ = typ | None
    return typ, default


def _option_type(spec: Option) -> tuple[Any, Any]:
    if spec.choices is None:  # TOML has booleans: "yes" or 1 is refused
        return Annotated[bool, Field(strict=True, description=spec.doc)], spec.default

    def check(v: str) -> str:
        allowed = spec.allowed_values()
        if v not in allowed:
            raise ValueError(f"allowed one of {list(allowed)}")
        return v

    return Annotated[str, AfterValidator(check), Field(description=spec.doc)], spec.default


@functools.cache
def block_model(cls: type, only: tuple[str, ...] | None = None) -> type[BaseModel]:
    """The pydantic model of a block's file table (cached per class); ``only`` restricts it to
    some fields (the ``[initial]`` table holds two fields of :class:`Scenario`)."""
    fields: dict[str, Any] = {}
    kind = getattr(cls, "kind", None)
    if isinstance(kind, str) and only is None:
        fields["kind"] = (Literal[kind], kind)
    for name, spec in file_fields(cls):
        if only is not None and name not in only:
            continue
        if isinstance(spec, Param):
            fields[name] = _param_type(spec)
        elif isinstance(spec, Option):
            fields[name] = _option_type(spec)
        elif name not in REGISTRY_TABLES:  # a nested block: its own table, its defaults
            sub = block_model(spec)
            fields[name] = (sub, Field(default_factory=sub))
    return create_model(f"{cls.__name__}Table", __base__=Strict, **fields)  # type: ignore


def file_fields(cls: type) -> list[tuple[str, Any]]:
    """The keys of a block's file table: its declared fields and ``file_inputs``, or what the
    class's own ``file_fields()`` declares (a block whose table is not its fields, e.g. the flat
    ``[sensors]`` table)."""
    if hasattr(cls, "file_fields"):
        return list(cls.file_fields())
    out: list[tuple[str, Any]] = list(fields_of(cls))
    out += [(n, dataclasses.replace(s, name=n)) for n, s in getattr(cls, "file_inputs",
                                                                     {}).items()]
    return out


def _specs(cls: type) -> dict[str, Param | Option]:
    return {n: s for n, s in file_fields(cls) if isinstance(s, (Param, Option))}


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------
def _loc_text(prefix: tuple[str, ...], loc: tuple[Any, ...]) -> str:
    return ".".join(str(x) for x in prefix + tuple(loc))


def pydantic_lines(exc: ValidationError, prefix: tuple[str, ...], cls: type | None) -> list[str]:
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        path = _loc_text(prefix, loc)
        if err["type"] == "extra_forbidden":
            table = _loc_text(prefix, loc[:-1]) or "the top level"
            lines.append(f"  {path}: unknown key in {table} (check the spelling; "
                         "`ptauv show` prints every key of a resolved scenario)")
            continue
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        extra = ""
        spec = None
        spec_cls = cls
        for part in loc:  # descend into nested blocks down to the field
            if spec_cls is None or not isinstance(part, str):
                break
            nested = dict(fields_of(spec_cls)).get(part)
            if isinstance(nested, type):
                spec_cls = nested
            else:
                spec = _specs(spec_cls).get(part)
                break
        if isinstance(spec, Param) and err["type"] in ("greater_than", "greater_than_equal",
                                                       "less_than", "less_than_equal"):
            extra = f" (allowed {spec.allowed()}" + (f"; {spec.why}" if spec.why else "") + ")"
        if err["type"] == "finite_number":
            msg = "must be a finite number"
        lines.append(f"  {path} = {err.get('input')!r}: {msg}{extra}")
    return lines


def rekey(message: str, prefix: Callable[[str], str | None]) -> str:
    """``message`` with the first key of each error line (``  KEY = …``, ``  KEY.sub: …``)
    replaced by ``prefix(KEY)`` where that is not None: a block's or a scenario's keys as the
    enclosing file writes them (``controller.kp`` → ``controllers.pd.kp`` in a compare file)."""
    out = []
    for line in message.splitlines():
        m = re.match(r"^  ([A-Za-z_]\w*)(?=[.\[ :=])", line)
        new = prefix(m.group(1)) if m else None
        out.append(f"  {new}{line[m.end(1):]}" if m and new is not None else line)
    return "\n".join(out)


def param_line(exc: ParameterError, prefix: str) -> str:
    field = exc.field
    msg = f"  {prefix}{field} = " + str(exc).split(" = ", 1)[1]
    return msg


class Errors(list):
    def table(self, name: str, cls: type, data: Any,
              only: tuple[str, ...] | None = None) -> dict[str, Any] | None:
        """Validate one table against its block's model; returns the values or None."""
        if not isinstance(data, Mapping):
            self.append(f"  {name} = {data!r}: must be a table ([{name}])")
            return None
        try:
            return block_model(cls, only).model_validate(dict(data)).model_dump()
        except ValidationError as exc:
            self.extend(pydantic_lines(exc, tuple(name.split(".")), cls))
            return None


def build_block(errors: Errors, where: str, cls: type, values: dict[str, Any]) -> Any:
    values = {k: v for k, v in values.items() if k != "kind"}
    nested = {n: s for n, s in fields_of(cls) if isinstance(s, type)}
    for n, sub in nested.items():
        if n in values and isinstance(values[n], dict):
            values[n] = build_block(errors, f"{where}.{n}", sub, values[n])
            if values[n] is None:
                return None
    try:
        if hasattr(cls, "from_file"):
            return cls.from_file(values)
        values = cls.apply_inputs(values) if hasattr(cls, "apply_inputs") else values
        return cls(**values)
    except ParameterError as exc:
        errors.append(param_line(exc, where + "."))
        return None
