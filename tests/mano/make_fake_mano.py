"""Writes a small model file with the layout of MANO_RIGHT.pkl (as the MANO authors distribute
it: a Python 2 pickle of a dict of numpy arrays, a chumpy Ch and a scipy sparse csc_matrix), made
of random numbers, with stand-in classes of the same module names (no chumpy or scipy needed),
and the vertices an independent numpy implementation of the MANO formulas gives for it.

usage: make_fake_mano.py OUT_DIR
writes OUT_DIR/MANO_RIGHT.pkl, OUT_DIR/expected.json
"""
import json, os, pickle, sys, types
import numpy as np

out = sys.argv[1]
rng = np.random.default_rng(7)

# Stand-ins with the module names MANO's pickle refers to.
def module(name):
    parts = name.split(".")
    for i in range(1, len(parts) + 1):
        n = ".".join(parts[:i])
        if n not in sys.modules:
            sys.modules[n] = types.ModuleType(n)
            if i > 1:
                setattr(sys.modules[".".join(parts[:i - 1])], parts[i - 1], sys.modules[n])
    return sys.modules[name]

class Ch(object):
    def __init__(self, x):
        self.x = x
        self._dirty_vars = set()
Ch.__module__ = "chumpy.ch"
module("chumpy.ch").Ch = Ch

class csc_matrix(object):
    def __init__(self, dense):
        data, indices, indptr = [], [], [0]
        for c in range(dense.shape[1]):
            for r in range(dense.shape[0]):
                if dense[r, c] != 0:
                    data.append(dense[r, c]); indices.append(r)
            indptr.append(len(data))
        self.data = np.array(data, dtype=np.float64)
        self.indices = np.array(indices, dtype=np.int32)
        self.indptr = np.array(indptr, dtype=np.int32)
        self._shape = dense.shape
        self.maxprint = 50
csc_matrix.__module__ = "scipy.sparse.csc"
module("scipy.sparse.csc").csc_matrix = csc_matrix

# A closed-bottom tube with an open top (the wrist opening): rings of 12.
rings, per = 10, 12
v = []
for i in range(rings):
    for k in range(per):
        a = 2 * np.pi * k / per
        v.append([0.01 * np.cos(a), 0.01 * np.sin(a), 0.01 * i])
v.append([0.0, 0.0, -0.005])  # bottom cap centre
v = np.array(v)
f = []
for i in range(rings - 1):
    for k in range(per):
        a, b = i * per + k, i * per + (k + 1) % per
        c, d = a + per, b + per
        f += [[a, b, d], [a, d, c]]
cap = len(v) - 1
for k in range(per):
    f.append([cap, (k + 1) % per, k])
f = np.array(f, dtype=np.uint32)
nv = len(v)

parents = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]
weights = rng.random((nv, 16)) ** 4
weights /= weights.sum(1, keepdims=True)
dense = np.zeros((16, nv))
for j in range(16):
    idx = rng.choice(nv, 5, replace=False)
    dense[j, idx] = rng.random(5)
    dense[j] /= dense[j].sum()
shapedirs = rng.normal(0, 1e-3, (nv, 3, 10))
posedirs = rng.normal(0, 1e-3, (nv, 3, 135))
q, _ = np.linalg.qr(rng.normal(size=(45, 45)))
hands_components = q.T * rng.uniform(0.2, 0.8, (45, 1))
hands_mean = rng.normal(0, 0.1, 45)

model = {
    # posedirs Fortran-ordered, as some numpy arrays in the real files are.
    "v_template": v, "f": f, "shapedirs": Ch(shapedirs), "posedirs": np.asfortranarray(posedirs), "weights": weights,
    "J_regressor": csc_matrix(dense), "J_regressor_prior": csc_matrix(dense),
    "kintree_table": np.array([[4294967295] + parents[1:], list(range(16))], dtype=np.int64),
    "J": dense @ v, "hands_components": hands_components, "hands_mean": hands_mean,
    "hands_coeffs": rng.normal(size=(4, 45)), "bs_style": "lbs", "bs_type": "lrotmin",
    "weights_prior": weights,
}

class Py2Pickler(pickle._Pickler):
    """Writes byte strings the way Python 2 did (BINSTRING), as the MANO files have them."""
    def save_bytes(self, obj):
        n = len(obj)
        if n < 256:
            self.write(pickle.SHORT_BINSTRING + bytes([n]) + obj)
        else:
            self.write(pickle.BINSTRING + n.to_bytes(4, "little") + obj)
        self.memoize(obj)
    dispatch = dict(pickle._Pickler.dispatch)
    dispatch[bytes] = save_bytes

with open(os.path.join(out, "MANO_RIGHT.pkl"), "wb") as fh:
    Py2Pickler(fh, protocol=2).dump(model)

# The MANO formulas, independently.
def rodrigues(r):
    t = np.linalg.norm(r)
    if t < 1e-12:
        return np.eye(3)
    k = r / t
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K

def mano(betas, pca):
    vs = v + shapedirs @ betas
    J = dense @ vs
    pose = np.zeros(48)
    pose[3:] = hands_mean + pca @ hands_components[: len(pca)]
    R = [rodrigues(pose[3 * j: 3 * j + 3]) for j in range(16)]
    feat = np.concatenate([(R[j] - np.eye(3)).ravel() for j in range(1, 16)])
    vp = vs + posedirs @ feat
    G = [None] * 16
    for j in range(16):
        T = np.eye(4); T[:3, :3] = R[j]
        T[:3, 3] = J[j] - (J[parents[j]] if j else 0)
        G[j] = T if j == 0 else G[parents[j]] @ T
    A = []
    for j in range(16):
        Gj = G[j].copy()
        Gj[:3, 3] -= Gj[:3, :3] @ J[j]
        A.append(Gj)
    A = np.array(A)
    T = np.einsum("vj,jab->vab", weights, A)
    vh = np.concatenate([vp, np.ones((nv, 1))], 1)
    return np.einsum("vab,vb->va", T, vh)[:, :3]

def mano_full(betas, full, orient, transl):
    """World vertices of the 45 finger axis-angles `full` (the mean included), placed as the MANO
    layers place them: R(orient) (v - J0) + J0 + transl."""
    vs = v + shapedirs @ betas
    J0 = (dense @ vs)[0]
    pca = np.linalg.lstsq(hands_components.T, full - hands_mean, rcond=None)[0]
    local = mano(betas, pca)
    return (local - J0) @ rodrigues(orient).T + J0 + transl

cases = []
for s in range(3):
    betas = rng.normal(0, 1, 10)
    pca = rng.normal(0, 1, 12)
    cases.append({"betas": betas.tolist(), "pca": pca.tolist(), "vertices": mano(betas, pca).tolist()})
# A captured pose: 45 finger axis-angles relative to the mean (flat_hand_mean=False), a global
# rotation and a translation, stored as a capture tool would (float32 .npz of batch shape
# (1, n), and JSON), with the vertices they stand for.
capture_betas = rng.normal(0, 1, 10)
capture_hand = rng.normal(0, 0.3, 45)
capture_orient = rng.normal(0, 0.8, 3)
capture_transl = rng.normal(0, 0.1, 3)
np.savez(os.path.join(out, "capture.npz"), hand_pose=capture_hand[None].astype(np.float64),
         global_orient=capture_orient[None], transl=capture_transl[None], betas=capture_betas[None],
         note=np.array(["not a pose"]))
json.dump({"hand_pose": capture_hand.tolist(), "global_orient": capture_orient.tolist(),
           "transl": capture_transl.tolist(), "betas": capture_betas.tolist()},
          open(os.path.join(out, "capture.json"), "w"))
full = hands_mean + capture_hand
capture = {"betas": capture_betas.tolist(), "hand_pose": capture_hand.tolist(), "global_orient": capture_orient.tolist(),
           "transl": capture_transl.tolist(), "full": full.tolist(), "hands_mean": hands_mean.tolist(),
           "pca45": np.linalg.lstsq(hands_components.T, full - hands_mean, rcond=None)[0].tolist(),
           "vertices": mano_full(capture_betas, full, capture_orient, capture_transl).tolist()}
json.dump({"vertices": nv, "faces": len(f), "cases": cases, "capture": capture}, open(os.path.join(out, "expected.json"), "w"))
print("ok", nv, len(f))
