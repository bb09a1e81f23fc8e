"""04: robustness of the adaptive law under +/-20 % hydrodynamic uncertainty (paper-fig3's own
spread), 200 runs on all cores, reproducible from the seed."""
import numpy as np

import hsuv

df = hsuv.montecarlo("paper-fig3", n=200, seed=1, progress=False)
ok = df[df.verdict == "tracked"]      # reached t_end is not enough: the run must be judged tracked
print(f"{len(ok)}/{len(df)} runs tracked; verdicts: {df.verdict.value_counts().to_dict()}")
print(f"max |e1| after the exit: median {np.degrees(ok.max_e1_after.median()):.3f} deg, "
      f"p95 {np.degrees(ok.max_e1_after.quantile(0.95)):.3f} deg")
