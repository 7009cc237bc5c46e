"""Materials: the classic reflection models (``models``) and, later, the
energy-conserving BSDFs of the Monte Carlo modes (``bsdf/``)."""
from .models import (  # noqa: F401
    BLINN_PHONG, PHONG, blinn_phong_lobe, blinn_phong_norm, blinn_phong_norm_approx,
    classic_factors, classic_shade, directional_albedo, model_id, normalize_coefficients,
    phong_lobe, phong_lobe_norm, pow_pos)
