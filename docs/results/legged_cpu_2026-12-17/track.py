import sys, math; import os; sys.path.insert(0, os.environ.get("WT","/work/wt-legged2"))
import torch, warp as wp; wp.config.quiet=True
from physics import EnvConfig, TransportEnv
env=TransportEnv(EnvConfig(num_envs=4, robot="legged", scenario="train", episode_length_s=100.0, seed=0))
env.reset_to(torch.tensor([[4.0,-4.0,0.0]]*4), torch.tensor([[[-3.0,-2.0,0.0],[-3.0,2.0,0.0]]]*4), torch.tensor([[[5.0,5.0]]]*4))
c=torch.zeros(4,2,3); c[0,0,0]=0.5; c[1,0,1]=0.3; c[2,0,2]=0.8
vel=[]; tilt=0; falls=0
for k in range(250):
    _,_,te,_,_=env.step(c); falls+=int(te.sum()); tilt=max(tilt,float(env.robot_tilt.max()))
    if k>=50:
        yaw=env.robot_pose[:,0,2]; v=env.robot_velocity[:,0]; co,si=yaw.cos(),yaw.sin()
        vel.append(torch.stack([co*v[:,0]+si*v[:,1], -si*v[:,0]+co*v[:,1], v[:,2]],-1))
m=torch.stack(vel).mean(0)
print(f"forward {m[0,0]:.3f} ({abs(m[0,0]-0.5)/0.5*100:.1f}%), sideways {m[1,1]:.3f} ({abs(m[1,1]-0.3)/0.3*100:.1f}%), turning {m[2,2]:.3f} ({abs(m[2,2]-0.8)/0.8*100:.1f}%), standing drift {float((env.robot_pose[3,0,:2]-torch.tensor([-3.0,-2.0])).norm()):.3f} m, max tilt {math.degrees(tilt):.1f} deg, falls {falls}")
