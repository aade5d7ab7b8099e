"""RPL runtime of the Structured Reactive Controller: fluents, plans as data, tasks, the
interpreter on virtual or real time, valves, process modules, plan library, revision rules.

Pure Python (stdlib only); the bus binding is built on top of :class:`ProcessModule`,
:class:`FluentTable`, :class:`RealtimeClock` and :meth:`Interpreter.post`. See docs/rpl.md.
"""

from .clocks import Clock, RealtimeClock, SettableTime, VirtualClock
from .executors import PrimitiveContext
from .expr import Call, ExecState, Expr, Op, Ref, ValueOf, and_, exec_state, fcall, not_, or_, ref, value_of
from .failures import Failure, PlanFailure, Stalled
from .fluent_table import FluentEntry, FluentTable
from .fluents import (DerivedFluent, Fluent, FluentRegistry, fl_and, fl_apply, fl_distance, fl_or,
                      truthy)
from .interpreter import Interpreter, TimerHandle
from .library import PlanLibrary, at_location_schema
from .macros import IPStep, ip_pipeline, ip_step
from .nodes import (REDUCTION, Node, achieve, at_location, drive, fail, if_, interrupt_primary,
                    loop, maintain, n_times, named, no_op, par, perceive, plan, pm_call, prim,
                    pulse, pursue, seq, set_fluent, set_state, swap_plan, top_level, try_all,
                    try_par, wait_for, wait_time, whenever, with_cleanup, with_failure_handler,
                    with_local_fluents, with_policy, with_valve)
from .printer import format_path, format_plan, format_task_path, format_task_tree
from .process_modules import (ACTIVE, DEACTIVATED, FAILED, IDLE, SUCCEEDED, Activation,
                              ProcessModule, ProcessModuleRegistry, SimulatedProcessModule)
from .query import Match, P, at_location_subplans, find, find_named, get_at, goal_of, goals, unify, walk
from .state import StateStore
from .tasks import Task, TaskStatus
from .trace import EventTrace, TraceEvent
from .transform import RevisionRule, insert_child, remove_child, replace_at, revise_running, without_step
from .valves import Valve, ValveTable

__all__ = [
    "ACTIVE", "Activation", "Call", "Clock", "DEACTIVATED", "DerivedFluent", "EventTrace",
    "ExecState", "Expr", "FAILED", "Failure", "Fluent", "FluentEntry", "FluentRegistry",
    "FluentTable", "IDLE", "IPStep", "Interpreter", "Match", "Node", "Op", "P", "PlanFailure",
    "PlanLibrary", "PrimitiveContext", "ProcessModule", "ProcessModuleRegistry", "REDUCTION",
    "RealtimeClock", "Ref", "RevisionRule", "SUCCEEDED", "SettableTime",
    "SimulatedProcessModule", "Stalled", "StateStore", "Task", "TaskStatus", "TimerHandle",
    "TraceEvent", "Valve", "ValveTable", "ValueOf", "VirtualClock", "achieve", "and_",
    "at_location", "at_location_schema", "at_location_subplans", "drive", "exec_state", "fail",
    "fcall", "find", "find_named", "fl_and", "fl_apply", "fl_distance", "fl_or", "format_path",
    "format_plan", "format_task_path", "format_task_tree", "get_at", "goal_of", "goals", "if_",
    "insert_child", "interrupt_primary", "ip_pipeline", "ip_step", "loop", "maintain",
    "n_times", "named", "no_op", "not_", "or_", "par", "perceive", "plan", "pm_call", "prim",
    "pulse", "pursue", "ref", "remove_child", "replace_at", "revise_running", "seq",
    "set_fluent", "set_state", "swap_plan", "top_level", "truthy", "try_all", "try_par",
    "unify", "value_of", "wait_for", "wait_time", "walk", "whenever", "with_cleanup",
    "with_failure_handler", "with_local_fluents", "with_policy", "with_valve", "without_step",
]
