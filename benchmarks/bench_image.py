"""Measured images -> Q: director error and defect precision/recall of from_image and
from_polscope on synthetic images of analytic few-defect fields (tests/textures.py).

Run: python benchmarks/bench_image.py   [--seeds N]

Targets (pooled over the seeds; 4-6 defects of +-1/2 per image, 256 x 256 px, l_n = 8 px):
  from_image     director error > 3 l_n from the defects: median <= 5 deg, p90 <= 12 deg;
                 defects within 2 l_n with the right charge: precision, recall >= 0.9
  from_polscope  2 deg azimuth noise: median error <= 1.5 deg; precision, recall >= 0.95
Each row reports the detector's defaults (with the confidence cut, if the detector has
one) and with ``min_confidence=0`` (every winding kept).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hyperseed_nb.sources.image import from_image  # noqa: E402
from hyperseed_nb.sources.polscope import from_polscope  # noqa: E402
from tests import textures as T  # noqa: E402


def _has_confidence() -> bool:
    from hyperseed_nb.topology.defects import DefectSettings

    return "min_confidence" in DefectSettings.__dataclass_fields__


def _score(make, seeds, confidence: bool):
    errs, hits = [], {"default": [0, 0, 0], "all": [0, 0, 0]}  # matched, found, true
    secs = []
    for seed in seeds:
        truth, build = make(seed)
        t0 = time.perf_counter()
        ds = build()
        secs.append(time.perf_counter() - t0)
        errs.append(T.director_error(ds, truth))
        runs = {"default": {}, "all": {"min_confidence": 0.0}} if confidence else {"default": {}}
        for key, opts in runs.items():
            found = ds.hyperseed.defects(**opts)
            P, R = T.match_defects(found, truth)
            m = round(R * len(truth.charges))
            h = hits[key]
            h[0] += m
            h[1] += len(found)
            h[2] += len(truth.charges)
    e = np.concatenate(errs)
    out = {"median": float(np.median(e)), "p90": float(np.percentile(e, 90)),
           "time": float(np.median(secs))}  # fmt: skip
    for key, (m, f, k) in hits.items():
        if f or k:
            out[key] = (m / f if f else 1.0, m / k if k else 1.0, f, k)
    return out


def image_case(*, l_n_given: bool, photons: float = 20.0, blur: float = 1.5, n: int = 256,
               l_n: float = 8.0, length: float = 3.0):  # fmt: skip
    def make(seed):
        k = 4 + seed % 3
        truth = T.truth_field(T.random_layout(k, seed), n=n, l_n=l_n, phase=0.7 * seed)
        img = T.filament_texture(truth, length=length, blur=blur, photons=photons, rng=seed)
        return truth, lambda: from_image(img, l_n=l_n if l_n_given else None)

    return make


def polscope_case(*, noise_deg: float = 2.0, n: int = 256, l_n: float = 8.0):
    def make(seed):
        k = 4 + seed % 3
        truth = T.truth_field(T.random_layout(k, seed), n=n, l_n=l_n, phase=0.7 * seed)
        az, ret = T.polscope_images(truth, noise_deg=noise_deg, rng=seed)
        return truth, lambda: from_polscope(az, ret, l_n=l_n)

    return make


def _line(name: str, r: dict, target: tuple[float, float, float] | None, conf: bool) -> str:
    s = f"  {name:<44} median {r['median']:5.2f}  p90 {r['p90']:5.2f} deg  "
    P, R, f, k = r["default"]
    s += f"P {P:.3f} R {R:.3f} ({f} found / {k} true)"
    if conf and "all" in r:
        P0, R0, f0, _ = r["all"]
        s += f"  | min_confidence=0: P {P0:.3f} R {R0:.3f} ({f0})"
    s += f"  {r['time']:.2f} s/image"
    if target is None:
        return s + "  (stress, no target)"
    med, p90, pr = target
    ok = r["median"] <= med and r["p90"] <= p90 and min(P, R) >= pr
    return s + f"  {'ok' if ok else 'MISSED'}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=12)
    args = ap.parse_args()
    seeds = range(args.seeds)
    conf = _has_confidence()
    print(f"{args.seeds} images per row, 4-6 defects each; detector "
          f"{'with' if conf else 'without'} a confidence cut (defaults)")  # fmt: skip
    img_t, pol_t = (5.0, 12.0, 0.9), (1.5, np.inf, 0.95)
    print("from_image (filaments 3 l_n long, blur 1.5 px, Poisson, peak ~20 counts):")
    rows = [
        ("l_n given (rho = l_n)", image_case(l_n_given=True), img_t),
        ("scales from the image", image_case(l_n_given=False), img_t),
        ("l_n given, 512 px, l_n 16 px", image_case(l_n_given=True, n=512, l_n=16.0), img_t),
        ("l_n given, dim (peak ~6 counts)", image_case(l_n_given=True, photons=6.0), None),
        ("scales from the image, dim", image_case(l_n_given=False, photons=6.0), None),
        ("l_n given, thick (blur 2.5 px)", image_case(l_n_given=True, blur=2.5), None),
        ("scales from the image, thick", image_case(l_n_given=False, blur=2.5), None),
    ]
    for name, make, target in rows:
        print(_line(name, _score(make, seeds, conf), target, conf))
    print("from_polscope (azimuth noise, retardance 20 nm x order + 0.5 nm noise):")
    for name, make, target in [
        ("2 deg azimuth noise", polscope_case(), pol_t),
        ("5 deg azimuth noise", polscope_case(noise_deg=5.0), None),
    ]:
        print(_line(name, _score(make, seeds, conf), target, conf))


if __name__ == "__main__":
    main()
