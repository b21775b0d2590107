import sys, time, torch, numpy as np
sys.path.insert(0,'/work/wt-legged')
import warp as wp; wp.config.quiet=True
from physics import EnvConfig, TransportEnv
env=TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="train", episode_length_s=100.0))
obj=torch.tensor([[0.0,0.0,0.0],[0.0,0.0,0.0]])
rob=torch.tensor([[[-0.60,0.0,0.0],[-3.0,4.0,0.0]],[[-3.0,-4.0,0.0],[-3.0,4.0,0.0]]])
env.reset_to(obj, rob, torch.tensor([[[5.0,5.0]],[[5.0,5.0]]]))
env.body_qd[1,0,0]=1.0
a=torch.zeros(2,2,3); a[0,0,0]=0.3
for k in range(150):
    obs,r,te,tr,info=env.step(a)
    if te.any(): print('terminated at', k, te, info['fallen'])
    if k==59: print('slide stop', float(env.object_pose[1,0]), 'closed form', 1/(2*0.5*9.81))
print('box moved', env.object_pose[0], 'robot', env.robot_pose[0,0], 'tilt', env.robot_tilt[0], 'contact', info['box_contact'][0])
