"""Learning and reporting on top of the planners: training scripts, evaluation, and the comparison report."""

from pathlib import Path

#: the zoo: the shipped policies' folders (``training/zoo/<name>``), one place for every module that reads or writes it
ZOO_DIR = Path(__file__).resolve().parent / "zoo"

#: the zoo folder (``training/zoo/<name>``) of the best single network: the example network of the benchmarks,
#: the tests and ``pkm compile``; renamed here when a better network replaces it in the zoo
BEST_NETWORK = "distil-accel-replan-effort3-int16"
