"""Case files: the schema, loading with locations and overrides, consistency checks, derived numbers."""

from csph.case.checks import check_case
from csph.case.derived import Derived, derive
from csph.case.loader import LoadedCase, load_case, load_case_text
from csph.case.schema import Case

__all__ = ["Case", "Derived", "LoadedCase", "check_case", "derive", "load_case", "load_case_text"]
