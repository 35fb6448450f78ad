import pytest

from kinverse import exceptions
from kinverse.exceptions import KinverseError, MissingDependencyError, require


def test_hierarchy():
    for name in ("ModelError", "URDFError", "InputError", "SolverError"):
        cls = getattr(exceptions, name)
        assert issubclass(cls, KinverseError) and issubclass(cls, ValueError)
    assert issubclass(MissingDependencyError, ImportError)


def test_require_names_the_extra():
    assert require("json", "plot").__name__ == "json"
    with pytest.raises(MissingDependencyError, match=r"pip install 'kinverse\[plot\]'"):
        require("kinverse_no_such_module", "plot")
