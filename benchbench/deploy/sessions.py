"""ONNX Runtime session options as every ONNX Runtime user of benchbench sets them: threads, execution mode,
graph optimisation and whether idle threads spin."""

from __future__ import annotations

from typing import Any

OPTIMISATION_LEVELS: tuple[str, ...] = ("disable", "basic", "extended", "all")
EXECUTION_MODES: tuple[str, ...] = ("sequential", "parallel")


def session_options(threads: int, mode: str, level: str, spinning: bool) -> Any:
    """SessionOptions for `threads` intra-op threads, an execution mode and a graph optimisation level."""
    import onnxruntime as ort

    if mode not in EXECUTION_MODES:
        raise ValueError(f"onnxruntime execution_mode {mode!r} is not one of {', '.join(EXECUTION_MODES)}")
    if level not in OPTIMISATION_LEVELS:
        raise ValueError(f"onnxruntime graph_optimization {level!r} is not one of {', '.join(OPTIMISATION_LEVELS)}")
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL if mode == "sequential" else ort.ExecutionMode.ORT_PARALLEL
    options.graph_optimization_level = {
        "disable": ort.GraphOptimizationLevel.ORT_DISABLE_ALL,
        "basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC,
        "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
        "all": ort.GraphOptimizationLevel.ORT_ENABLE_ALL,
    }[level]
    # idle worker threads spinning for work steal the cores from the rest of the pipeline
    options.add_session_config_entry("session.intra_op.allow_spinning", "1" if spinning else "0")
    return options
