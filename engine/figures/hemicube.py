"""The hemicube's item buffer (Cohen & Greenberg 1985, steps 1–3) for one
patch of the convergence figure's box: the five faces unfolded into a cross
around the top face, each pixel coloured by the patch it sees; the JSON has
the row F_i· those pixels give (step 4–5, the delta form factors summed per
patch) and checks it against hemicube_matrix's row.
"""
import numpy as np

from .convergence import box_scene


def unfold(faces):
    """(2 res, 2 res) int32 cross of the five face buffers (radiosity.formfactors
    .face_ids order: top, +t, −t, +s, −s); each side is turned so that its
    zenith row meets the top face's edge; −2 outside the cross."""
    top = faces[0]
    res = top.shape[0]
    h = res // 2
    out = np.full((2 * res, 2 * res), -2, np.int32)
    out[h:h + res, h:h + res] = top                       # rows along s, columns along t
    # +t: right of the top; its columns run along n x t = s (top's rows)
    out[h:h + res, h + res:] = faces[1][::-1].T
    # -t: left; columns along -s
    out[h:h + res, :h] = faces[2].T[::-1]
    # +s: below; columns along -t
    out[h + res:, h:h + res] = faces[3][::-1, ::-1]
    # -s: above; columns along t
    out[:h, h:h + res] = faces[4]
    return out


def measure(patch_size=0.25, res=64, patch=None):
    """Item buffer of one floor patch's hemicube (the one nearest the floor's
    centre unless ``patch`` is given) and what it sums to."""
    from ..radiosity import formfactors as ff
    from ..radiosity.patches import make_patches
    p = make_patches(box_scene(), patch_size)
    if patch is None:
        floor = np.flatnonzero(p.normal[:, 2] > 0.9)
        patch = int(floor[np.argmin(np.linalg.norm(p.centroid[floor, :2] - 0.5, axis=1))])
    faces, deltas = ff.hemicube_item_buffer(p, patch, res)
    row = np.zeros(p.count)
    for ids, dl in zip(faces, deltas):
        np.add.at(row, ids[ids >= 0], dl[ids >= 0])
    F = ff.hemicube_matrix(p, res)
    seen = np.flatnonzero(row > 0)
    return {"patch": patch, "patches": int(p.count), "res": int(res),
            "centroid": p.centroid[patch].tolist(), "normal": p.normal[patch].tolist(),
            "pixels_per_face": [int((f >= 0).sum()) for f in faces],
            "empty_pixels": int(sum((f < 0).sum() for f in faces)),
            "patches_seen": int(seen.size), "row_sum": float(row.sum()),
            "max_diff_to_hemicube_matrix_row": float(np.abs(row.astype(np.float32) - F[patch]).max()),
            "largest": [{"patch": int(j), "F": float(row[j])} for j in seen[np.argsort(-row[seen])][:8]],
            "_faces": faces, "_material": p.material}


def fig_hemicube(fig, patch_size=0.25, res=64):
    """The unfolded item buffer, patches in random colours (the red wall's in reds)."""
    r = measure(patch_size, res)
    faces, mat = r.pop("_faces"), r.pop("_material")
    cross = unfold(faces)
    rng = np.random.default_rng(3)
    col = 0.35 + 0.6 * rng.random((len(mat), 3))
    col[mat == 1] = np.c_[0.7 + 0.3 * rng.random((mat == 1).sum()), 0.15 * rng.random(((mat == 1).sum(), 2))]
    img = np.ones(cross.shape + (3,))
    img[cross >= 0] = col[cross[cross >= 0]]
    img[cross == -1] = 0.0                                 # inside the cube but nothing seen
    ax = fig.add_subplot()
    ax.imshow(img, interpolation="nearest")
    ax.set_axis_off()
    ax.set_title(f"Hemicube item buffer of patch {r['patch']} (floor centre, {r['patches']} patches, "
                 f"{res}² top): {r['patches_seen']} patches seen, Σ F = {r['row_sum']:.4f}", fontsize=8)
    return r
