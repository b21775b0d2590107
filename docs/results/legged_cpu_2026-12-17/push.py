import sys, os, json, dataclasses, math, time
sys.path.insert(0, os.environ.get("WT", "/work/wt-legged2"))
import torch, numpy as np, warp as wp; wp.config.quiet=True
from physics import EnvConfig, TransportEnv
from physics import legged as L
n=int(os.environ.get("N", "1")); T=float(os.environ.get("T", "3.0")); v=float(os.environ.get("V", "0.3"))
env=TransportEnv(EnvConfig(num_envs=n, robot="legged", scenario="train", episode_length_s=100.0))
par=dataclasses.replace(env.robot_model.params, **json.loads(os.environ.get('PAR','{}')))
env.robot_model.params=par; env.robot_model._trot=L.trot_params(par)
obj=torch.zeros(n,3); rob=torch.tensor([[[-0.60-0.02*e,0.0,0.0],[-3.0,4.0,0.0]] for e in range(n)])
env.reset_to(obj, rob, torch.tensor([[[5.0,5.0]]]*n))
a=torch.zeros(n,2,3); a[:,0,0]=v
steps=int(T/0.02); tilt=0; fell=False; log=[]
for k in range(steps):
    obs,r,te,tr,info=env.step(a)
    tilt=max(tilt, float(env.robot_tilt[:,0].max()))
    if te.any(): fell=True; print('terminated at', k, info['fallen']); break
    if k%25==24: log.append((round((k+1)*0.02,2), round(float(env.object_pose[0,0]),3), round(float(env.robot_pose[0,0,0]),3), round(float(env.body_q[0,1,2]),3)))
print("t, box x, robot x, trunk z:", log)
print(f"box moved {float(env.object_pose[:,0].mean()):.3f} (min {float(env.object_pose[:,0].min()):.3f}) per env {[round(float(x),3) for x in env.object_pose[:,0]]} max tilt {math.degrees(tilt):.1f} deg fell {fell} box y {float(env.object_pose[:,1].abs().max()):.3f} yaw {float(env.object_pose[:,2].abs().max()):.3f}")
