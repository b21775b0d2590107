import sys, time, torch, numpy as np, os
sys.path.insert(0, os.environ.get("WT", "/work/wt-legged2"))
import warp as wp; wp.config.quiet=True
from physics import EnvConfig, TransportEnv
n=int(sys.argv[1]); steps=int(sys.argv[2]) if len(sys.argv)>2 else 20
t0=time.time()
env=TransportEnv(EnvConfig(num_envs=n, robot="legged"))
tb=time.time()-t0
env.reset()
g=torch.Generator().manual_seed(0)
for _ in range(3): env.step(torch.rand(n,2,3,generator=g)*2-1)
t0=time.time(); c0=time.process_time()
for _ in range(steps): env.step(torch.rand(n,2,3,generator=g)*2-1)
dt=time.time()-t0; cpu=time.process_time()-c0
print(f"n={n} build={tb:.1f}s env_steps/s={n*steps/dt:.1f} step_ms={1000*dt/steps:.1f} per_cpu_s={n*steps/cpu:.1f}", flush=True)
