"""Score policies against the reference consensus law (1.0 = as good as the law, higher is better).

Any object with SB3's ``predict()`` can be scored, a trained model as well as an analytic law;
``quadform eval --policy PATH`` does the same for a trained run folder. Run:
``python examples/score_policy.py``.
"""

import os

from baselines import ConsensusPolicy, ZeroPolicy
from baselines.evaluation import format_report, report
from quadform_env.task.config import build_task

TINY = os.environ.get("QUADFORM_EXAMPLE_BUDGET") == "tiny"
suite = "quick" if TINY else "standard"  # quick: 8 episodes; standard: 31, with the paper's 100 s

law = ConsensusPolicy.for_task(build_task(), "joint")  # the centralised oracle
for name, policy in (("joint", law), ("zero", ZeroPolicy())):
    print(f"scoring {name} on the {suite} suite (a progress bar on stderr)", flush=True)
    result = report(policy, name, suite, progress=True)
    print(f"\n{name}: score {result['score']:.3f}")
    print(format_report(result))
