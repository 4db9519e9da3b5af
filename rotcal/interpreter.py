"""Runs a checked program against a Machine: a tree walk, one handler per statement type.

The interpreter owns scopes and calls, units and locks at run time, the journal, and a clean
abort: any error stops motion, keeps everything measured so far, and records where it
happened. It holds no physics and no image code: machine actions go through the `Machine`
protocol, image measurements through a `Vision` object.
"""

from __future__ import annotations

import contextlib
import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rotcal import ast, shutdown, uncertainty
from rotcal.check import CheckedProgram
from rotcal.diagnostics import LocatedError
from rotcal.evaluate import Evaluator
from rotcal.machine import Frame, LensData, Machine, MachineError, Window, lens_data
from rotcal.primitives import registry as primitives
from rotcal.primitives.base import region_value, window_of
from rotcal.record import (
    GUARDED_ACCEPTANCE,
    SIMPLE_ACCEPTANCE,
    CheckEntry,
    RecordError,
    RunRecord,
    budget_table,
    decide,
    shown_unit,
    uncertainty_json,
    value_json,
)
from rotcal.store import CalibrationStore, StoreError
from rotcal.units import (
    ANGLE,
    DIMENSIONLESS,
    LENGTH,
    PIXEL,
    Dimension,
    DimensionError,
    Quantity,
    display_unit,
    suffix_mismatch,
)
from rotcal.values import (
    EvalError,
    Record,
    Value,
    Vector,
    kind_of,
    list_of,
    quantity,
    sequence,
    truth,
    whole_number,
)
from rotcal.vision.contracts import Vision
from rotcal.vision.types import VisionError
from rotcal.walk import descendants
from rotcal.written import written_unit

MAX_CALL_DEPTH = 64


class RunError(Exception):
    """The program cannot go on; `span` is the statement or expression at fault."""

    def __init__(self, message: str, span: ast.Span) -> None:
        self.message = message
        self.span = span
        super().__init__(f"{span}: {message}")


@dataclass
class RunOutcome:
    status: str  # "completed" or "aborted"
    error: dict[str, Any] | None
    checks_failed: int
    result: dict[str, Any]

    @property
    def exit_code(self) -> int:
        if self.status != "completed":
            return 3
        return 4 if self.checks_failed else 0


class _Return(Exception):
    def __init__(self, value: Value | None) -> None:
        self.value = value


Progress = Callable[[ast.Stmt, float], None]


@dataclass
class _Scope:
    variables: dict[str, Value] = field(default_factory=dict)
    procedure: str | None = None  # None: the main program's scope
    call: ast.Span | None = None  # where the procedure was called


class Interpreter:
    def __init__(self, program: CheckedProgram, machine: Machine, record: RunRecord,
                 vision: Vision, progress: Progress | None = None,
                 store: CalibrationStore | None = None) -> None:
        self.program = program
        self.store = store
        self.machine = machine
        self.record = record
        self.vision = vision
        self.progress = progress
        self.scopes: list[_Scope] = [_Scope()]
        self.locked: dict[str, ast.Span] = {}
        self.last_frame: Frame | None = None
        self.last_image: str | None = None  # where the last frame was saved, if it was
        self.current: ast.Stmt | None = None
        self.pending: dict[str, Any] | None = None  # the calibration to commit at the end
        self._giving_values = {  # procedures some `return` of which gives a value
            name for name, p in program.procedures.items()
            if any(isinstance(n, ast.Return) and n.value is not None
                   for s in p.body for n in descendants(s))}
        self.evaluate = Evaluator(self._lookup, self)
        self.primitives = _Run(self)  # what the machine expressions' actions may ask
        self._param_defaults = {s.name: s.default for p in program.unit.programs()
                                for s in p.statements if isinstance(s, ast.Param)}
        self._nominal_pixel_reads: list[tuple[ast.Span, float]] = []  # camera_pixel_size()
        self._pixel_calibrations: list[int] = []  # stored calibrations holding a pixel size
        self._started = time.monotonic()
        self._clock0 = 0.0
        self._handlers: dict[type[Any], Callable[[Any], None]] = {
            ast.ProgramHeader: _nothing, ast.Param: _nothing, ast.Procedure: _nothing,
            ast.Include: self._include, ast.Return: self._return, ast.Assign: self._assign,
            ast.Append: self._append, ast.Move: self._move, ast.Rotate: self._rotate,
            ast.Home: self._home, ast.Lock: self._lock, ast.Unlock: self._unlock,
            ast.Capture: self._capture, ast.ExprStmt: self._expression,
            ast.Repeat: self._repeat, ast.For: self._for, ast.If: self._if,
            ast.Report: self._report, ast.CheckWithin: self._check_within,
            ast.CheckBetween: self._check_between, ast.Assert: self._assert,
            ast.SaveCalibration: self._save, ast.Budget: self._budget,
        }

    # ------------------------------------------------------------ running
    def run(self) -> RunOutcome:
        """Run the program; however it ends, the machine is stopped if it did not complete,
        the record is written, and only then is a calibration committed to the store."""
        error: dict[str, Any] | None = None
        shutdown.start_raising()
        try:
            try:
                self._clock0 = self.machine.clock_s()
                self.record.journal("start", program=self.program.name, params={
                    k: value_json(v, k) for k, v in self.program.params.items()})
                self._journal_notices(self.program.unit.root.span)  # given while connecting
                for axis in ("X", "Y", "Z"):
                    if self.machine.axes.is_locked(axis):
                        self.machine.axes.unlock(axis)
                self._block(self.program.unit.root.statements)
                shutdown.stop_raising()
            except BaseException as exc:
                shutdown.stop_raising()
                error = self._abort(exc)
                if not isinstance(exc, Exception | KeyboardInterrupt | shutdown.Interrupted):
                    raise
        except shutdown.Interrupted as late:  # landed before stop_raising took effect
            error = self._abort(late)
        return self._finish(error)

    def _finish(self, error: dict[str, Any] | None) -> RunOutcome:
        """The record first (atomically), then the calibration it names, so the store and
        the record never disagree about whether the run completed."""
        status = "aborted" if error else "completed"
        machine_time = self.machine.clock_s() - self._clock0
        self._journal_quietly("end", status=status, machine_time_s=machine_time)
        self.record.provenance["machine_time_s"] = machine_time
        self.record.provenance["wall_time_s"] = time.monotonic() - self._started
        self._flag_nominal_pixel_size()
        try:
            result = self._write_result(status, error)
        except OSError as exc:
            error = self._record_error(f"the run record cannot be written: {exc}")
            status, result = "aborted", self._write_result_quietly("aborted", error)
        if status == "completed" and self.pending is not None:
            try:
                self._commit(self.pending)
                result = self._write_result(status, None)
            except StoreError as exc:
                error = self._record_error(f"the calibration was not saved: {exc}")
                status, result = "aborted", self._write_result_quietly("aborted", error)
            except OSError:
                pass  # committed, and result.json already says completed
        self.record.close()
        failed = sum(1 for c in self.record.checks if not c.passed)
        return RunOutcome(status, error, failed, result)

    def _write_result(self, status: str, error: dict[str, Any] | None) -> dict[str, Any]:
        extra = {"unreported_values": self._unreported_values()} if error else None
        return self.record.write_result(status, error=error, extra=extra)

    def _write_result_quietly(self, status: str, error: dict[str, Any]) -> dict[str, Any]:
        """A last try at an aborted record after a failed write; what it would have said."""
        try:
            return self._write_result(status, error)
        except OSError:
            return self.record.result(status, error=error)

    def _record_error(self, message: str) -> dict[str, Any]:
        """An error of the run's end (a write, the store), placed at the line reached."""
        self._stop_machine()
        span = self.current.span if self.current is not None else self.program.unit.root.span
        return self._error(message, span, [])

    def _error(self, message: str, span: ast.Span, called_from: list[dict[str, Any]],
               **more: Any) -> dict[str, Any]:
        """The record's `error`, journaled as the run's `abort`."""
        error = {"message": message, "file": span.file, "line": span.line,
                 "column": span.column, "called_from": called_from, **more}
        self._journal_quietly("abort", **error)
        return error

    def _commit(self, calibration: dict[str, Any]) -> None:
        """Save the run's calibration, naming its run record, once that record says
        completed; the record then gains the store's row number."""
        assert self.store is not None
        saved = self.store.save(self.program.name, str(self.record.out_dir), calibration,
                                {**self.record.provenance,
                                 "run_record": str(self.record.result_path)})
        calibration["store"] = {"path": str(getattr(self.store, "path", "")), "id": saved.id,
                                "saved_at": saved.saved_at}
        self._journal_quietly("calibration_committed", id=saved.id, saved_at=saved.saved_at)

    def _journal_quietly(self, event: str, **fields: Any) -> None:
        """A journal line on the way out, where a failing disk must not stop the shutdown."""
        with contextlib.suppress(OSError):
            self.record.journal(event, **fields)

    def _stop_machine(self) -> None:
        """Stop all motion, and say so in the journal: whenever a run does not complete."""
        self.machine.stop()
        self._journal_quietly("machine_stop")
        for notice in self.machine.take_notices():  # what the stop itself was told
            self._journal_quietly("machine_warning", message=notice)

    def _abort(self, exc: BaseException) -> dict[str, Any]:
        self._stop_machine()
        span = self.current.span if self.current is not None else ast.NO_SPAN
        if isinstance(exc, RunError | LocatedError):
            message, span = exc.message, exc.span
        elif isinstance(exc, MachineError):
            message = f"machine error: {exc}"
        elif isinstance(exc, VisionError):
            message = f"vision: {exc}"
        elif isinstance(exc, shutdown.Interrupted):
            message = f"interrupted by {exc.signal_name}"
        elif isinstance(exc, KeyboardInterrupt):
            message = "interrupted by SIGINT"
        elif isinstance(exc, RecordError):
            message = f"the run record cannot be written: {exc}"
        elif isinstance(exc, RecursionError):
            message = ("the program nests procedure calls and expressions too deeply to run; "
                       "split deep expressions or call chains")
        else:
            message = f"internal error ({type(exc).__name__}: {exc}); please report it"
            self._journal_quietly("internal_error", traceback=traceback.format_exc())
        signal = ({"signal": getattr(exc, "signal_name", "SIGINT")}
                  if isinstance(exc, shutdown.Interrupted | KeyboardInterrupt) else {})
        return self._error(message, span, self._call_chain(), **signal)

    def _call_chain(self) -> list[dict[str, Any]]:
        """The procedure calls under way, innermost first: where each call was made and the
        procedure it called. Empty in the main program."""
        return [{"file": s.call.file, "line": s.call.line, "column": s.call.column,
                 "procedure": s.procedure}
                for s in reversed(self.scopes) if s.call is not None]

    def _unreported_values(self) -> list[dict[str, Any]]:
        """Every variable of the scopes live at an abort whose value is not in the record's
        `values` as it stands: the main program's, then each called procedure's locals."""
        kept = []
        for scope in self.scopes:
            for name, value in scope.variables.items():
                shown = value_json(value, name)
                reported = self.record.values.get(name, {})
                if {k: reported.get(k) for k in shown} != shown:
                    kept.append({"name": name, "procedure": scope.procedure, **shown})
        return kept

    def _block(self, statements: Iterable[ast.Stmt]) -> None:
        for statement in statements:
            self.current = statement
            if self.progress is not None:
                self.progress(statement, time.monotonic() - self._started)
            try:
                self._handlers[type(statement)](statement)
            except (EvalError, uncertainty.BudgetError) as exc:
                raise RunError(str(exc), statement.span) from None
            except OverflowError as exc:  # a budget's squares, beyond a float's range
                raise RunError(f"arithmetic overflow: {exc}", statement.span) from None
            finally:
                self._journal_notices(statement.span)

    def _journal_notices(self, span: ast.Span) -> None:
        """The drivers' warnings, journaled at the statement that drew them (even when it
        failed: a warning before an abort is evidence)."""
        for notice in self.machine.take_notices():
            with contextlib.suppress(OSError):
                self._log("machine_warning", span, message=notice)

    # ------------------------------------------------------------ names and calls
    def _lookup(self, name: ast.Name) -> Value:
        scope = self.scopes[-1].variables
        if name.id in scope:
            return scope[name.id]
        if name.id in self.program.params:
            return self.program.params[name.id]
        raise RunError(f"'{name.id}' has no value here (it is set on a path not taken)",
                       name.span)

    def _log(self, event: str, span: ast.Span, **fields: Any) -> None:
        """A journal line for something done at `span` (its file and line), and inside a
        procedure the calls that led there (`called_from`, innermost first)."""
        chain = self._call_chain()
        where = {"called_from": chain} if chain else {}
        self.record.journal(event, file=span.file, line=span.line, **where, **fields)

    def _set(self, name: str, value: Value) -> None:
        self.scopes[-1].variables[name] = value

    def call_procedure(self, node: ast.Call, args: list[Value], *,
                       value_used: bool = True) -> Value:
        procedure = self.program.procedures[node.func]
        if len(self.scopes) > MAX_CALL_DEPTH:
            raise RunError(f"procedures call each other more than {MAX_CALL_DEPTH} deep",
                           node.span)
        self._log("call", node.span, procedure=node.func)
        for name, arg in zip(procedure.params, args, strict=True):
            _refuse_mismatch(name, arg, node.span)
        self.scopes.append(_Scope(dict(zip(procedure.params, args, strict=True)), node.func,
                                  node.span))
        caller = self.current
        value: Value = ()
        try:
            self._block(procedure.body)
            if value_used and node.func in self._giving_values:
                raise RunError(f"procedure '{node.func}' ended without returning a value, "
                               "and this call uses one", node.span)
        except _Return as ret:
            value = ret.value if ret.value is not None else ()
        # on an error the scope stays: the abort names the calls under way and keeps the
        # procedure's values
        self.scopes.pop()
        self.current = caller
        return value

    # ------------------------------------------------------------ statements
    def _expression(self, s: ast.ExprStmt) -> None:
        call = s.value
        if isinstance(call, ast.Call) and call.func in self.program.procedures:
            # a call on a line of its own: whatever it returns, or not, is not used
            self.call_procedure(call, [self.evaluate(a) for a in call.args], value_used=False)
        else:
            self.evaluate(s.value)

    def _include(self, s: ast.Include) -> None:
        included = self.program.unit.include_of(s)
        if included is not None:
            self._block(included.statements)

    def _return(self, s: ast.Return) -> None:
        raise _Return(None if s.value is None else self.evaluate(s.value))

    def _assign(self, s: ast.Assign) -> None:
        self._bind(s.name, self.evaluate(s.value), s.span)

    def _bind(self, name: str, value: Value, span: ast.Span) -> None:
        """Give `name` a value, refusing one whose unit contradicts the name's suffix
        (`x_deg` holding a length): the checker's rule, where it could not know the type."""
        _refuse_mismatch(name, value, span)
        self._set(name, value)

    def _append(self, s: ast.Append) -> None:
        current = sequence(self._lookup(ast.Name(id=s.name, span=s.span)), f"'{s.name}'")
        self._bind(s.name, list_of((*current, self.evaluate(s.value))), s.span)

    def _length(self, expr: ast.Expr, what: str) -> float:
        q = self.evaluate.quantity(expr, what)
        if q.dim != LENGTH:
            raise RunError(f"{what} must be a length, not {q}", expr.span)
        return float(q.value)

    def _plain(self, expr: ast.Expr, what: str) -> float:
        q = self.evaluate.quantity(expr, what)
        if not q.dim.is_dimensionless:
            raise RunError(f"{what} must be a plain number, not {q}", expr.span)
        return float(q.value)

    def move_axes(self, targets_mm: Mapping[str, float], span: ast.Span) -> None:
        for axis in targets_mm:
            if axis in self.locked:
                raise RunError(f"axis {axis} is locked (since line {self.locked[axis].line})",
                               span)
        self._log("move", span, targets_mm=dict(targets_mm))
        self.machine.axes.move_to(targets_mm)

    def _move(self, s: ast.Move) -> None:
        targets: dict[str, float] = {}
        for target in s.targets:
            value = self._length(target.value, f"the move of {target.axis}")
            if target.mode == "by":
                value += self.machine.axes.read(target.axis)
            targets[target.axis] = value
        self.move_axes(targets, s.span)

    def _rotate(self, s: ast.Rotate) -> None:
        q = self.evaluate.quantity(s.value, "a table rotation")
        if q.dim != ANGLE:
            raise RunError(f"a table rotation must be an angle, not {q}", s.value.span)
        angle = math.degrees(q.value)
        if s.mode == "by":
            angle += self.machine.table.read_angle()
        self._log("rotate", s.span, target_deg=angle)
        self.machine.table.rotate_to(angle)

    def _home(self, s: ast.Home) -> None:
        if self.locked:
            axes = ", ".join(sorted(self.locked))
            raise RunError(f"cannot home while {axes} is locked", s.span)
        self._log("home", s.span)
        self.machine.axes.home()
        self.machine.table.home()

    def _lock(self, s: ast.Lock) -> None:
        for axis in s.axes:
            self.machine.axes.lock(axis)
            self.locked[axis] = s.span
        self._log("lock", s.span, axes=list(s.axes))

    def _unlock(self, s: ast.Unlock) -> None:
        for axis in s.axes:
            self.machine.axes.unlock(axis)
            self.locked.pop(axis, None)
        self._log("unlock", s.span, axes=list(s.axes))

    def grab(self, span: ast.Span, save: bool, window: Window | None = None) -> Frame:
        frame = self.machine.camera.capture(window)
        self.last_frame = frame
        image = self.record.save_image(frame.pixels, frame.bit_depth) if save else None
        self.last_image = image
        self._log("capture", span, image=image, bit_depth=frame.bit_depth,
                  readings_mm=dict(frame.readings_mm), table_deg=frame.table_deg,
                  window=frame.sensor_window.record())
        return frame

    def _capture(self, s: ast.Capture) -> None:
        window = None
        if s.region is not None:  # the window of the sensor the region is
            window = window_of(region_value(self.primitives, s.region),
                               self.machine.camera.shape, s.region.span)
        self.grab(s.span, save=True, window=window)

    def _repeat(self, s: ast.Repeat) -> None:
        count = whole_number(self.evaluate(s.count), "the repeat count")
        for i in range(count):
            if s.var is not None:
                self._set(s.var, Quantity(float(i)))
            self._block(s.body)

    def _for(self, s: ast.For) -> None:
        for item in sequence(self.evaluate(s.iterable), "what 'for' runs over"):
            self._bind(s.var, item, s.span)
            self._block(s.body)

    def _if(self, s: ast.If) -> None:
        for branch in s.branches:
            if truth(self.evaluate(branch.condition), "a condition"):
                self._block(branch.body)
                return
        if s.orelse is not None:
            self._block(s.orelse)

    def _report(self, s: ast.Report) -> None:
        for item in s.items:
            value = self._lookup(ast.Name(id=item.name, span=item.span))
            uncertainty = (None if item.uncertainty is None
                           else self._reported_uncertainty(item, value))
            self.record.report(item.name, value, item.description, uncertainty)
            self._log("report", s.span, name=item.name, **self.record.values[item.name])

    def _reported_uncertainty(self, item: ast.ReportItem, value: Value) -> dict[str, Any]:
        assert item.uncertainty is not None
        items = value if isinstance(value, tuple) else (value,)
        dims = {v.dim for v in items if isinstance(v, Quantity | Vector)}
        if len(dims) != 1 or not all(isinstance(v, Quantity | Vector) for v in items):
            raise RunError(f"only a quantity carries an uncertainty; '{item.name}' is "
                           f"{kind_of(value)}", item.uncertainty.span)
        expanded, k, budget = self._expanded(item.uncertainty, dims.pop(), item.name,
                                             "uncertainty")
        return uncertainty_json(expanded, k, budget, item.name,
                                self._written_unit(item.uncertainty))

    def _expanded(self, expr: ast.Expr, dim: Dimension, name: str,
                  noun: str) -> tuple[Quantity, float | None, str | None]:
        """A reported uncertainty or a guard band: a quantity of `name`'s dimension, or a
        budget (`length_um`, or its `length_um.U`) whose U and k it takes; never negative."""
        budget = self._budget_named(expr)
        value = self.evaluate(expr) if budget is None else budget[1]
        k = None
        if isinstance(value, Record) and value.kind == "budget":
            k_value = value.fields.get("k")
            k = k_value.value if isinstance(k_value, Quantity) else None
            value = value.fields["U"]
        article = "an" if noun[0] in "aeiou" else "a"
        if not isinstance(value, Quantity):
            raise RunError(f"{article} {noun} must be a quantity or a budget, not "
                           f"{kind_of(value)}", expr.span)
        if value.dim != dim:
            raise RunError(f"'{name}' is {kind_of(Quantity(0.0, dim))} but its {noun} is "
                           f"{kind_of(value)}", expr.span)
        if value.value < 0:
            raise RunError(f"{article} {noun} cannot be negative ({value})", expr.span)
        return value, k, None if budget is None else budget[0]

    def _budget_named(self, expr: ast.Expr) -> tuple[str, Record] | None:
        """The budget `expr` names (`length_um`) or takes the U of (`length_um.U`)."""
        name = expr.target if isinstance(expr, ast.Attribute) and expr.name == "U" else expr
        if not isinstance(name, ast.Name) or name.id not in self.scopes[-1].variables:
            return None
        value = self.scopes[-1].variables[name.id]
        if not (isinstance(value, Record) and value.kind == "budget"):
            return None
        return name.id, value

    def _written_unit(self, expr: ast.Expr) -> str | None:
        """The unit `expr`'s figures are written in (rotcal.written); a name is a parameter
        unless a variable of this scope has it."""
        local = self.scopes[-1].variables
        return written_unit(expr, lambda n: None if n in local else self._param_defaults.get(n))

    def _record_check(self, s: ast.CheckWithin | ast.CheckBetween, nominal: Quantity | None,
                      low: Quantity, high: Quantity, written: str | None) -> None:
        """Decide a check and record it, its figures in the unit of the name's suffix, else
        `written` (the unit its tolerance or limits are written in)."""
        name = s.name
        value = quantity(self._lookup(ast.Name(id=name, span=s.span)), f"'{name}'")
        for bound in (low, high, *([nominal] if nominal else [])):
            if bound.dim != value.dim:
                raise RunError(f"'{name}' is {kind_of(value)} but a limit is {kind_of(bound)}",
                               s.span)
        guard = (None if s.guard is None
                 else self._expanded(s.guard, value.dim, name, "guard band")[0])
        passed, verdict = decide(value.value, low.value, high.value,
                                 None if guard is None else guard.value)
        unit, factor = shown_unit(name, value.dim, written)

        def show(q: Quantity) -> float:
            return q.value / factor

        entry = CheckEntry(
            name=name, value=show(value), nominal=None if nominal is None else show(nominal),
            lower=show(low), upper=show(high), unit=unit, passed=passed, line=s.span.line,
            rule=SIMPLE_ACCEPTANCE if guard is None else GUARDED_ACCEPTANCE,
            guard=None if guard is None else show(guard), verdict=verdict)
        self.record.check(entry)
        self._log("check", s.span, **{k: v for k, v in entry.to_json().items() if k != "line"})

    def _check_within(self, s: ast.CheckWithin) -> None:
        nominal = self.evaluate.quantity(s.nominal, "a nominal value")
        tolerance = self.evaluate.quantity(s.tolerance, "a tolerance")
        if tolerance.value < 0:
            raise RunError(f"a tolerance cannot be negative ({tolerance})", s.tolerance.span)
        if tolerance.dim != nominal.dim:
            raise RunError(f"the nominal is {kind_of(nominal)} but the tolerance is "
                           f"{kind_of(tolerance)}", s.tolerance.span)
        low = Quantity(nominal.value - tolerance.value, nominal.dim)
        high = Quantity(nominal.value + tolerance.value, nominal.dim)
        written = self._written_unit(s.tolerance) or self._written_unit(s.nominal)
        self._record_check(s, nominal, low, high, written)

    def _check_between(self, s: ast.CheckBetween) -> None:
        low = self.evaluate.quantity(s.low, "a lower limit")
        high = self.evaluate.quantity(s.high, "an upper limit")
        self._record_check(s, None, low, high,
                           self._written_unit(s.low) or self._written_unit(s.high))

    def _assert(self, s: ast.Assert) -> None:
        if not truth(self.evaluate(s.condition), "an assertion"):
            raise RunError(f"assertion failed: {s.message}", s.span)

    def _save(self, s: ast.SaveCalibration) -> None:
        calibration: dict[str, Any] = {}
        for item in s.items:
            value = self.evaluate(item.value)
            if item.name == "origin":
                calibration["origin_mm"] = _vector(value, LENGTH, "origin", item.span)
            elif item.name == "direction":
                d = _vector(value, DIMENSIONLESS, "direction", item.span)
                norm = math.sqrt(sum(c * c for c in d))
                if norm == 0:
                    raise RunError("a calibration's direction cannot be zero", item.span)
                calibration["direction"] = [c / norm for c in d]
            else:
                _refuse_mismatch(item.name, value, item.span)
                calibration[item.name] = value_json(value, item.name)
        if self.store is not None:
            self.pending = calibration  # committed once the record says completed
        self.record.calibration = calibration
        self._log("save_calibration", s.span, calibration=calibration)

    def _budget(self, s: ast.Budget) -> None:
        components: list[uncertainty.Component] = []
        inputs: dict[str, Dimension] = {}
        output: Dimension | None = None
        for comp in s.components:
            sensitivity = (Quantity(1.0) if comp.sensitivity is None else
                           self.evaluate.quantity(comp.sensitivity, "a sensitivity"))
            if comp.kind == "A":
                values = [quantity(v, f"each value of '{comp.name}'") for v in
                          sequence(self.evaluate(comp.value), f"type A '{comp.name}'")]
                dims = {v.dim for v in values}
                if len(dims) > 1:
                    raise RunError(f"the values of '{comp.name}' mix units", comp.value.span)
                dim = values[0].dim if values else DIMENSIONLESS
                made = uncertainty.type_a([v.value for v in values], comp.method,  # type: ignore[arg-type]
                                          comp.name, sensitivity.value)
            else:
                half = self.evaluate.quantity(comp.value, f"type B '{comp.name}'")
                dim = half.dim
                made = uncertainty.type_b(half.value, comp.method, comp.name,  # type: ignore[arg-type]
                                          sensitivity.value)
            contribution = dim * sensitivity.dim
            if output is not None and contribution != output:
                raise RunError(f"'{comp.name}' contributes {display_unit(contribution)}, the "
                               f"others {display_unit(output)}", comp.span)
            output = contribution
            inputs[comp.name] = dim
            components.append(made)
        assert output is not None  # the checker refuses an empty budget
        k = 2.0 if s.coverage is None else self._plain(s.coverage, "the coverage factor")
        combined = uncertainty.combine(components, k)
        mc = None
        if s.trials is not None:
            trials = whole_number(self.evaluate(s.trials), "the number of trials")
            seed = 1 if s.seed is None else whole_number(self.evaluate(s.seed), "the seed")
            mc = uncertainty.monte_carlo(components, trials, seed)
        _refuse_mismatch(s.name, Quantity(combined.uc, output), s.span)
        fields: dict[str, Value] = {"uc": Quantity(combined.uc, output),
                                    "U": Quantity(combined.U, output), "k": Quantity(k)}
        if mc is not None:
            fields |= {"uc_mc": Quantity(mc.u, output), "low_mc": Quantity(mc.low, output),
                       "high_mc": Quantity(mc.high, output)}
        fields |= {c.name: Quantity(c.u, inputs[c.name]) for c in components}
        self._set(s.name, Record("budget", fields))
        table = budget_table(s.name, s.description, components, inputs, output, combined, mc)
        self.record.budgets.append(table)
        self._log("budget", s.span, **table)

    def call_runtime(self, node: ast.Call, args: list[Value]) -> Value:
        """The functions that read the run's context (builtins.RUNTIME_FUNCTIONS)."""
        if node.func == "camera_pixel_size":
            # the camera's nominal (data-sheet) pixel size in object space, mm/px
            nominal = self.machine.camera.pixel_size_mm
            self._nominal_pixel_reads.append((node.span, nominal))
            self._log("nominal_pixel_size", node.span, value=nominal, unit="mm/px")
            return Quantity(nominal, LENGTH / PIXEL)
        if node.func == "camera_size":  # a frame's columns (u) and rows (v)
            rows, columns = self.machine.camera.shape
            return Record("camera size", {"u": Quantity(float(columns), PIXEL),
                                          "v": Quantity(float(rows), PIXEL)})
        if self.store is None:
            raise RunError("no calibration store is configured for this run", node.span)
        if node.func == "has_calibration":
            program = args[0] if args else None
            if program is not None and not isinstance(program, str):
                raise RunError(f"has_calibration() takes a program name, not "
                               f"{kind_of(program)}", node.span)
            try:
                return self.store.has(program)
            except StoreError as exc:
                raise RunError(str(exc), node.span) from None
        return self._calibration(node, args)

    def _calibration(self, node: ast.Call, args: list[Value]) -> Value:
        """`calibration()`: the latest calibration, one program's latest, or a numbered one."""
        assert self.store is not None
        try:
            if not args:
                stored = self.store.latest()
            elif isinstance(args[0], str):
                stored = self.store.latest(args[0])
            else:
                stored = self.store.get(whole_number(args[0], "a calibration number"))
        except StoreError as exc:
            raise RunError(str(exc), node.span) from None
        self._log("use_calibration", node.span, id=stored.id,
                            program=stored.program, saved_at=stored.saved_at)
        used = self.record.provenance.setdefault("calibrations_used", [])
        if all(u["id"] != stored.id for u in used):
            used.append({"id": stored.id, "program": stored.program,
                         "saved_at": stored.saved_at, "run_dir": stored.run_dir,
                         "values": dict(stored.calibration)})
        value = calibration_value(stored.id, stored.calibration, node.span)
        if any(isinstance(v, Quantity) and v.dim == LENGTH / PIXEL
               for v in value.fields.values()):
            self._pixel_calibrations.append(stored.id)
        return value

    def _flag_nominal_pixel_size(self) -> None:
        """Say in the record when the run read the camera's nominal pixel size and no
        stored calibration holding a pixel size (a value in mm/px): its lengths measured in
        pixels then rest on the data sheet's figure, not a calibrated one."""
        if not self._nominal_pixel_reads or self._pixel_calibrations:
            return
        places = dict.fromkeys(f"{span.file}:{span.line}" for span, _ in self._nominal_pixel_reads)
        self.record.provenance["nominal_pixel_size"] = {
            "value": self._nominal_pixel_reads[-1][1], "unit": "mm/px", "read_at": list(places)}

    # ------------------------------------------------------------ machine expressions
    def primitive(self, node: ast.Expr) -> Value:
        return primitives.primitive_of(node).run(node, self.primitives)

    def reading(self, node: ast.Reading) -> Value:
        if node.axis == "table":
            return Quantity(math.radians(self.machine.table.read_angle()), ANGLE)
        return Quantity(self.machine.axes.read(node.axis), LENGTH)


def _refuse_mismatch(name: str, value: Value, span: ast.Span) -> None:
    """The suffix rule at run time (`x_deg` cannot hold a length), for every name a value
    is given: variables, procedure parameters, saved calibration values, budgets."""
    for q in _quantities_in(value):
        problem = suffix_mismatch(name, q.dim)
        if problem is not None:
            raise RunError(problem, span)


def _quantities_in(value: Value) -> list[Quantity | Vector]:
    """The numbers with units a value holds: itself, or a list's items (nested lists too)."""
    if isinstance(value, Quantity | Vector):
        return [value]
    if isinstance(value, tuple):
        return [q for item in value for q in _quantities_in(item)]
    return []


def calibration_value(number: int, saved: Mapping[str, Any], span: ast.Span) -> Record:
    """A stored calibration as the language sees it: its number, `origin` and `direction`
    when it has them (an axis calibration), and each further value saved with its unit."""
    fields: dict[str, Value] = {"id": Quantity(float(number))}
    try:
        if "origin_mm" in saved:
            fields["origin"] = Vector(tuple(float(v) for v in saved["origin_mm"]), LENGTH)
        if "direction" in saved:
            fields["direction"] = Vector(tuple(float(v) for v in saved["direction"]))
    except (TypeError, ValueError):
        raise RunError(f"calibration {number} has an unreadable origin or direction",
                       span) from None
    for name, entry in saved.items():
        if name in fields or not isinstance(entry, dict) or "value" not in entry:
            continue
        unit = entry.get("unit")
        value = entry["value"]
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue
        try:
            fields[name] = Quantity.of(float(value), None if unit in (None, "1")
                                       else str(unit).replace("µ", "u"))
        except DimensionError:
            continue  # a unit the language cannot write stays in the store only
    return Record("calibration", fields)


def _vector(value: Value, dim: Dimension, what: str, span: ast.Span) -> list[float]:
    if not isinstance(value, Vector) or value.dim != dim:
        raise RunError(f"a calibration's {what} must be a vector, not {kind_of(value)}", span)
    factor = dim.display_factor()
    return [v / factor for v in value.values]


def _nothing(statement: ast.Stmt) -> None:
    """Declarations are handled by the checker; at run time they do nothing."""


class _Run:
    """What a primitive's action may ask of the run (primitives.base.RunContext)."""

    def __init__(self, interpreter: Interpreter) -> None:
        self._run = interpreter

    @property
    def vision(self) -> Vision:
        return self._run.vision

    @property
    def lens(self) -> LensData:
        return lens_data(self._run.machine.camera)

    @property
    def last_image(self) -> str | None:
        return self._run.last_image

    def evaluate(self, expr: ast.Expr) -> Value:
        return self._run.evaluate(expr)

    def length(self, expr: ast.Expr, what: str) -> float:
        return self._run._length(expr, what)

    def reading(self, axis: str) -> float:
        return self._run.machine.axes.read(axis)

    def is_locked(self, axis: str) -> bool:
        return axis in self._run.locked

    def move(self, axis: str, position_mm: float, span: ast.Span) -> None:
        self._run.move_axes({axis: position_mm}, span)

    @property
    def sensor(self) -> tuple[int, int]:
        return self._run.machine.camera.shape

    def grab(self, span: ast.Span, save: bool, window: Window | None = None) -> Frame:
        return self._run.grab(span, save, window)

    @property
    def last_frame(self) -> Frame | None:
        return self._run.last_frame

    def keep(self, frame: Frame) -> str:
        image = self._run.record.save_image(frame.pixels, frame.bit_depth)
        self._run.last_image = image
        return image

    def log(self, event: str, span: ast.Span, **fields: Any) -> None:
        self._run._log(event, span, **fields)
