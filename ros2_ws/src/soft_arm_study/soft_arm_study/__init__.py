"""Studies of soft_arm scenarios at scale (Step 16): a study file (study_file.py) expands into
cases (cases.py), each a complete scenario run by run_case.py on an engine (engine.py: Dask
distributed, a LocalCluster by default), recorded one row a case (results.py: resumable, one
Parquet table) and reported (report.py: plots and a Markdown summary). `study` is cli.py."""

__all__ = ["Case", "DaskEngine", "Study", "StudyError", "expand", "load_study", "run_study"]


def __getattr__(name):
    if name in ("Study", "StudyError", "load_study"):
        from . import study_file
        return getattr(study_file, name)
    if name in ("Case", "expand"):
        from . import cases
        return getattr(cases, name)
    if name == "DaskEngine":
        from .engine import DaskEngine
        return DaskEngine
    if name == "run_study":
        from .cli import run_study
        return run_study
    raise AttributeError(name)
