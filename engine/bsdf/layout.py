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
# Lobe weights and colours.  A Principled row has W_LAYER = (1-m)(1-t), MT_METAL = m,
# W_GLASS = (1-m)t and every colour = base; a node material (engine/shader) mixes closures
# into these additively: Mix(Diffuse, Glossy) is exactly W_DIFF and the metal lobe.
MT_WLAYER = 21     # weight of the dielectric specular layer over the diffuse base (MT_BASE)
MT_WGLASS = 22     # weight of the glass lobe
MT_MCOL = 23       # 3: metal lobe colour (Schlick F0 when MT_MFRES = 1, plain tint when 0)
MT_TCOL = 26       # 3: glass refraction tint
MT_GRCOL = 29      # 3: glass reflection tint (white for Principled, the colour for Glass BSDF)
MT_DIFF = 32       # 3: bare Lambert albedo (Diffuse BSDF), not under the specular layer
MT_TRANSP = 35     # 3: transparent (straight-through) weight (Transparent BSDF, 1 - alpha)
MT_MFRES = 38      # fraction of the metal lobe with Schlick Fresnel (Principled) vs none (Glossy)
MT_TRANSL = 39     # 3: diffuse transmission albedo (Translucent BSDF): colour / pi below the surface
MT_ONR = 42        # Oren–Nayar roughness σ of the diffuse lobes (Diffuse BSDF roughness, Principled
                   # Diffuse Roughness; one weight-averaged σ); 0: Lambert
MT_DWT = 43        # summed closure weight of the bare diffuse lobe (MT_DIFF / MT_DWT: its colour)
MT_HOLD = 44       # Holdout weight: cuts the film's alpha where camera rays see it (PATH)
MT_SHEEN = 45      # 3: sheen lobe colour (Σ closure weight × colour; Principled: × Sheen Weight × Tint)
MT_SHEEN_R = 48    # sheen roughness (weight-averaged over the sheen closures)
MT_SHEEN_KIND = 49  # 0: microfiber (Cycles' Sheen, LTC), 1: Ashikhmin velvet
MT_COAT = 50       # Principled Coat: weight c of the coat lobe (summed closure weight × Coat Weight)
MT_COAT_ALPHA = 51 # coat GGX alpha = Coat Roughness^2 (alpha^2 <= DELTA_ALPHA2: a delta coat)
MT_COAT_ETA = 52   # Coat IOR (>= 1; 1: no coat reflection, the tint still absorbs)
MT_COAT_TINT = 53  # 3: Coat Tint (absorption at normal incidence, clamped to [0, 1])
MT_SHEEN_L = 56    # Principled sheen layering: the lobes below (coat, metal, glass, layer) are scaled
                   # by clamp(1 − MT_SHEEN_L · albedo(μ, r), 0, 1) (Cycles' closure_layering_weight);
                   # 0 for a bare Sheen BSDF (no layering)
MT_STINT = 57     # 3: Principled Specular Tint − 1 of the dielectric specular layer (0: white, the
                   # default): its Fresnel F0 · tint → 1 at grazing (Cycles' generalised Schlick with
                   # the real Fresnel curve's interpolation factor), weight-averaged over the layer
MT_F82B = 60       # 3: the metal lobe's F82-tint term b (Cycles' fresnel_f82tint_B of the base and
                   # min(Specular Tint, 1)): F = Schlick(F0, μ) − b μ (1 − μ)^6; 0: plain Schlick
MT_ASPECT = 63     # anisotropy of the metal and dielectric-layer GGX lobes: aspect k − 1 (0: isotropic);
                   # α_x = α / k along the tangent, α_y = α k (α = MT_ALPHA stays sqrt(α_x α_y), which is
                   # what Cycles' energy compensation and layering albedo read); the glass lobe and the
                   # coat stay isotropic (Cycles' Principled)
MT_TANG = 64       # 3: world-space tangent the anisotropic lobes' x axis follows (projected onto the
                   # shading normal when the frame is built; engine/bsdf/frame.shading_frame)
MT_GTINT = 67      # 3: Principled Specular Tint − 1 of the glass part (0: white): its reflection's Fresnel
                   # F0 · tint → 1 at grazing, the refraction gets 1 − that (Cycles' generalised Schlick
                   # with reflection_tint = the tint), weight-averaged over the glass part
MT_COATN = 70      # 3: the coat's own normal where it differs from the row's shading normal (0: the same):
                   # world space in an evaluated row; PATH rewrites it into the local shading frame in
                   # its per-hit copy before evaluating the BSDF (integrators/path.py _coat_frame_row)
MT_SIZE = 73

BSDF_LAMBERT = 0
BSDF_PRINCIPLED = 1
BSDF_PHONG = 2
BSDF_BLINN_PHONG = 3

DELTA_ALPHA2 = 1e-7   # Cycles: alpha_x * alpha_y <= 1e-7 is a sharp (delta) lobe
