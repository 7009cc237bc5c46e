"""Colour figures of the chapter, from engine.color / engine.gamut.

Each ``fig_*`` takes a matplotlib Figure and returns the numbers behind it
(JSON-ready): the RGB cube, the HSV hexcone, CMY, the CIE xy diagram with the
sRGB gamut triangle, a two-light mixing line and a three-light triangle, and
the 8-bit non-uniformity (CIELAB ΔE between neighbouring codes, linear vs
sRGB-encoded).
"""
import numpy as np

from .. import color, gamut

D65_XYZ = color.linear_rgb_to_xyz(np.ones(3))      # the white of linear Rec.709 (Y = 1)


def xyz_to_lab(xyz, white=D65_XYZ):
    """CIE 1976 L*a*b* of XYZ (..., 3) against ``white`` (CIE 15: the cube root with
    its linear segment below (6/29)³)."""
    t = np.asarray(xyz, np.float64) / white
    d = 6.0 / 29.0
    f = np.where(t > d ** 3, np.cbrt(t), t / (3 * d * d) + 4.0 / 29.0)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def fig_rgb_cube(fig, n=24):
    """The three visible faces of the RGB cube (R, G, B axes) in their colours."""
    ax = fig.add_subplot(projection="3d")
    s = np.linspace(0, 1, n)
    a, b = np.meshgrid(s, s)
    one = np.ones_like(a)
    for X, Y, Z in ((one, a, b), (a, one, b), (a, b, one)):
        rgb = np.stack([X, Y, Z], -1)
        ax.plot_surface(X, Y, Z, facecolors=color.srgb_encode(rgb), shade=False, rstride=1, cstride=1)
    ax.set_xlabel("R"); ax.set_ylabel("G"); ax.set_zlabel("B")
    ax.set_title("RGB cube (linear values, shown sRGB-encoded)")
    corners = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], float)
    return {"corners_rgb": corners.tolist(), "corners_hsv": color.rgb_to_hsv(corners).tolist()}


def fig_hsv_hexcone(fig, n=256):
    """The hexcone's top (V = 1) seen from above: hue the angle, S the distance
    from the axis along the hexagon (max − min over max)."""
    ax = fig.add_subplot()
    xs = np.linspace(-1.05, 1.05, n)
    X, Y = np.meshgrid(xs, -xs)
    h = (np.degrees(np.arctan2(Y, X)) + 360.0) % 360.0
    # hexagonal radius: the distance to the hexagon edge in direction h
    sector = np.radians((h % 60.0) - 30.0)
    r_edge = np.cos(np.radians(30.0)) / np.cos(sector)
    s = np.hypot(X, Y) / r_edge
    inside = s <= 1.0
    rgb = color.hsv_to_rgb(np.stack([h, np.clip(s, 0, 1), np.ones_like(h)], -1))
    img = np.where(inside[..., None], rgb, 1.0)
    ax.imshow(color.srgb_encode(img), extent=(-1.05, 1.05, -1.05, 1.05))
    hues = np.arange(6) * 60.0
    verts = color.hsv_to_rgb(np.stack([hues, np.ones(6), np.ones(6)], -1))
    for hh, v in zip(hues, verts):
        ax.annotate(f"H={hh:.0f}°", (np.cos(np.radians(hh)), np.sin(np.radians(hh))), fontsize=8,
                    ha="center")
    ax.set_axis_off()
    ax.set_title("HSV hexcone, V = 1 (Smith 1978)")
    return {"vertex_hues": hues.tolist(), "vertex_rgb": verts.tolist()}


def fig_cmy(fig):
    """Subtractive CMY: each ink removes its complement from white."""
    ax = fig.add_subplot()
    inks = {"C": [1, 0, 0], "M": [0, 1, 0], "Y": [0, 0, 1]}
    n = 300
    xs = np.linspace(-1.6, 1.6, n)
    X, Y = np.meshgrid(xs, -xs)
    centres = {"C": (-0.45, 0.3), "M": (0.45, 0.3), "Y": (0.0, -0.45)}
    cmy = np.zeros((n, n, 3))
    for k, (cx, cy) in centres.items():
        cmy += ((X - cx) ** 2 + (Y - cy) ** 2 < 0.8 ** 2)[..., None] * np.array(inks[k], float)
    rgb = color.cmy_to_rgb(np.clip(cmy, 0, 1))
    ax.imshow(color.srgb_encode(rgb))
    ax.set_axis_off()
    ax.set_title("CMY = 1 − RGB: overlapping inks")
    prim = np.eye(3)
    return {"cmy_of_rgb_primaries": color.rgb_to_cmy(prim).tolist(),
            "rgb_of_cmy_inks": color.cmy_to_rgb(prim).tolist()}


def fig_xy(fig, two=(480.0, 580.0), three=(450.0, 520.0, 620.0)):
    """CIE 1931 xy: spectral locus, purple line, the sRGB triangle, a line of the
    mixes of two spectral lights and the triangle of three."""
    ax = fig.add_subplot()
    nm, xy = gamut.spectral_locus()
    ax.plot(np.r_[xy[:, 0], xy[0, 0]], np.r_[xy[:, 1], xy[0, 1]], "k-", lw=1)
    prim_xy = color.xyz_to_xyY(color.linear_rgb_to_xyz(np.eye(3)))[:, :2]   # from the matrix itself
    tri = np.r_[prim_xy, prim_xy[:1]]
    ax.plot(tri[:, 0], tri[:, 1], "-", color="tab:blue", label="sRGB / Rec.709 gamut")
    loc = dict(zip(np.round(nm).astype(int), xy))
    p2 = np.array([loc[int(w)] for w in two])
    line = gamut.mix_line(p2[0], p2[1], 20)
    ax.plot(line[:, 0], line[:, 1], "o-", ms=2, color="tab:orange", label=f"mixes of {two[0]:.0f} + {two[1]:.0f} nm")
    p3 = np.array([loc[int(w)] for w in three])
    t3 = np.r_[p3, p3[:1]]
    ax.plot(t3[:, 0], t3[:, 1], "--", color="tab:green", label="mixes of " + " + ".join(f"{w:.0f}" for w in three) + " nm")
    white = color.D65_WHITE_XY
    ax.plot(*white, "k+", ms=8, label="D65 white")
    ax.set_xlabel("x"); ax.set_ylabel("y"); ax.set_aspect("equal")
    ax.set_xlim(0, 0.8); ax.set_ylim(0, 0.9)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title("CIE 1931 chromaticity diagram")
    # the two-light line passes (nearly) through white when the lights are complementary
    d = p2[1] - p2[0]
    dist_white = float(abs(d[0] * (white[1] - p2[0, 1]) - d[1] * (white[0] - p2[0, 0])) / np.linalg.norm(d))
    return {"gamut_vertices_xy": prim_xy.tolist(), "white_xy": list(map(float, white)),
            "two_lights_nm": list(two), "two_lights_xy": p2.tolist(), "two_light_line_distance_to_white": dist_white,
            "three_lights_nm": list(three), "three_lights_xy": p3.tolist(),
            "white_in_three_light_triangle": bool(gamut.mix_triangle_contains(*p3, np.array(white))),
            "srgb_primaries_in_three_light_triangle": gamut.mix_triangle_contains(*p3, prim_xy).tolist()}


def fig_8bit(fig):
    """8-bit grey codes: CIELAB ΔE between neighbouring codes when the code is the
    linear value (k/255) and when it is sRGB-encoded (decode(k/255))."""
    ax = fig.add_subplot()
    k = np.arange(256) / 255.0
    out = {}
    for name, lin in (("linear", k), ("sRGB", color.srgb_decode(k))):
        lab = xyz_to_lab(color.linear_rgb_to_xyz(np.repeat(lin[:, None], 3, 1)))
        de = np.linalg.norm(np.diff(lab, axis=0), axis=1)
        ax.semilogy(np.arange(1, 256), np.maximum(de, 1e-3), label=f"{name} codes")
        out[name] = {"max_dE": float(de.max()), "min_dE": float(de.min()), "argmax": int(np.argmax(de)) + 1,
                     "steps_over_1": int((de > 1.0).sum())}
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="ΔE = 1 (just noticeable)")
    ax.set_xlabel("8-bit code"); ax.set_ylabel("ΔE*ab to the previous code")
    ax.legend(fontsize=8)
    ax.set_title("8-bit quantisation: perceptual step between neighbouring greys")
    return out
