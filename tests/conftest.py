import numpy as np
import pytest
import yaml

from lipphys import fem, mesh
from lipphys.deform import StrainSolver


@pytest.fixture(scope="session")
def config():
    with open("config.yaml") as fh:
        return yaml.safe_load(fh)


@pytest.fixture(scope="session")
def lip():
    return mesh.build_mesh()


@pytest.fixture(scope="session")
def moduli(lip):
    return mesh.face_moduli(lip.face_region, 1.0, 2.0, 0.05)


@pytest.fixture(scope="session")
def K(lip, moduli):
    return fem.assemble_stiffness(lip.nodes, lip.faces, moduli, 0.01)


@pytest.fixture(scope="session")
def free(lip):
    return fem.free_dofs(len(lip.nodes), lip.fixed)


@pytest.fixture(scope="session")
def solver(K, free):
    return StrainSolver.from_stiffness(K, free)


@pytest.fixture()
def rng():
    return np.random.default_rng(12345)
