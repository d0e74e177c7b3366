"""Chapter 2 (the KR6 R900 model) executes and publishes the key numbers."""
import pytest
from nbtools import run_notebook


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("02_kr6_model", tmp_path_factory.mktemp("nb02"))


@pytest.mark.notebook
def test_golden_fk(glued):
    assert glued["kr6_fk_zero"] == pytest.approx([980.0, 0.0, 435.0], abs=1e-9)
    assert glued["kr6_golden_fk_error"] < 1e-6
    assert glued["kr6_urdf_vs_mdh"] < 1e-9


@pytest.mark.notebook
def test_identifiability(glued):
    assert glued["kr6_rank"] == 20
    assert glued["kr6_n_null"] == 4
    assert set(glued["kr6_fixed_parameters"]) == {"dalpha6", "da6", "dd3", "dtheta6"}
    assert glued["kr6_rank_off_axis"] == 23


@pytest.mark.notebook
def test_error_distribution(glued):
    # default errors (0.5 mm, 0.0015 rad) move the flange by about a millimetre or two
    assert 0.3 < glued["kr6_mean_error_norm"] < 5.0
    assert glued["kr6_max_error_norm"] > glued["kr6_mean_error_norm"]
    # errors of the size of the paper's GA initialisation range (up to 1e-2 rad) are several times larger
    assert glued["kr6_mean_error_norm_paper_range"] > 2 * glued["kr6_mean_error_norm"]


@pytest.mark.notebook
def test_eq5_sign_typo(glued):
    # the paper's Eq. 5 as printed is no rotation; with the signs corrected it is robocal.kinematics.mdh_transform
    assert glued["kr6_eq5_printed_orthogonality"] > 0.1
    assert glued["kr6_eq5_printed_vs_mdh"] > 1.0
    assert glued["kr6_eq5_corrected_vs_mdh"] < 1e-9
    assert glued["kr6_eq5_printed_det_90"] == pytest.approx(-1.0, abs=1e-12)  # a reflection at 90 deg
