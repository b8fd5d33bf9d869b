"""Score a saved dataset with energies alone and energies + the classical window statistics."""
import sys, json, numpy as np, pyarrow.parquet as pq
from robofdc.diagnosis import DiagnosisSettings, split_indices, evaluate
from robofdc.diagnosis.dataset import read_dataset
path = sys.argv[1]; seed = int(sys.argv[2]); kernels = tuple(sys.argv[3].split(","))
feats, label, run = read_dataset(path)
t = pq.read_table(path)
cl = np.stack([t.column(f"classical.{k}{j}").to_numpy() for k in ("torque", "step") for j in range(1, 7)], axis=1)
cl = np.maximum(cl.astype(float), 1e-12)
run_class = np.zeros(int(run.max()) + 1, dtype=np.int8); np.maximum.at(run_class, run, label)
st = DiagnosisSettings(baselines=())
train, test = split_indices(label, run, run_class, "run", st.test_fraction, seed)
aug = {f"{k}+cl": np.concatenate([v, cl], axis=1) for k, v in feats.items() if k in ("NHVSO", "ANHVSO")}
aug["cl only"] = cl
res = evaluate({**feats, **aug}, label, train, test, st, kernels, seed)
for name, r in res.items():
    print(name, {k: round(100 * r["kernels"][k]["accuracy"]["average"], 1) for k in kernels},
          {c: round(100 * v, 1) for c, v in r["kernels"][kernels[-1]]["accuracy"].items()})
