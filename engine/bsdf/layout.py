"""Column layout of the packed material table ``mt`` (M, MT_SIZE) float64."""
MT_TYPE = 0        # BSDF_* type id
MT_BASE = 1        # 3: base colour
MT_ALPHA = 4       # GGX alpha = roughness^2
MT_DELTA = 5       # 1: specular lobes are delta (alpha^2 <= 1e-7)
MT_METAL = 6       # metallic weight
MT_TRANS = 7       # transmission weight
MT_ETA = 8         # adjusted IOR (Principled v2 specular level)
MT_F0 = 9          # dielectric F0 after the specular level
MT_KD = 10         # 3: classic diffuse kd (PHONG / BLINN types)
MT_KS = 13         # 3: classic specular ks
MT_N = 16          # classic exponent n
MT_EMIT = 17       # 3: emitted radiance (two-sided)
MT_MS = 20         # 1: multiple-scattering energy compensation (Cycles' Multiscatter GGX)
MT_SIZE = 21

BSDF_LAMBERT = 0
BSDF_PRINCIPLED = 1
BSDF_PHONG = 2
BSDF_BLINN_PHONG = 3

DELTA_ALPHA2 = 1e-7   # Cycles: alpha_x * alpha_y <= 1e-7 is a sharp (delta) lobe
