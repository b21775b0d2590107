from scipy.spatial.transform import Rotation as R
import time, sys, numpy as np, warp as wp, newton, math
wp.config.quiet=True
sys.path.insert(0,'/work/wt-legged')
from physics import legged as L
P=str(L.GO1_MJCF)
N=int(sys.argv[1]) if len(sys.argv)>1 else 4
cmd=[float(x) for x in sys.argv[2].split(',')] if len(sys.argv)>2 else [0.5,0,0]
T=float(sys.argv[3]) if len(sys.argv)>3 else 5.0
import os, json, dataclasses
par=dataclasses.replace(L.LeggedRobotParams(), **json.loads(os.environ.get('PAR','{}')))
def world():
    w=newton.ModelBuilder()
    box=w.add_body(xform=wp.transform((3.0,0.0,0.175),wp.quat_identity()),label="box")
    w.add_shape_box(box,hx=0.295,hy=0.295,hz=0.175,cfg=newton.ModelBuilder.ShapeConfig(mu=0.5,density=11.0/(0.59*0.59*0.35)))
    for i,y in enumerate((-1.5,1.5)):
        w.add_mjcf(P, xform=wp.transform((-2.0,y,0.0),wp.quat_identity()), enable_self_collisions=False)
    return w
off=L.env_offsets(N,True)
b=newton.ModelBuilder(); b.add_ground_plane(cfg=newton.ModelBuilder.ShapeConfig(mu=0.5)); b.replicate(world(),N,separate_worlds=False,xforms=[wp.transform((float(o[0]),float(o[1]),0.0),wp.quat_identity()) for o in off])
m=b.finalize('cpu')
s=newton.solvers.SolverMuJoCo(m,use_mujoco_cpu=True)
s0,s1=m.state(),m.state(); c=m.control()
nb=m.body_count//N; nq=m.joint_coord_count//N; nd=m.joint_dof_count//N
q=s0.joint_q.numpy()
for e in range(N):
    for r in range(2):
        q[e*nq+7+r*19+7:e*nq+7+r*19+19]=np.tile(par.standing_pose,4)
s0.joint_q.assign(q); newton.eval_fk(m,s0.joint_q,s0.joint_qd,s0)
trunk=wp.array(np.array([[e*nb+1,e*nb+14] for e in range(N)]).reshape(-1),dtype=wp.int32)
qst=wp.array(np.array([[e*nq+14,e*nq+33] for e in range(N)]).reshape(-1),dtype=wp.int32)
dst=wp.array(np.array([[e*nd+12,e*nd+30] for e in range(N)]).reshape(-1),dtype=wp.int32)
cm=np.zeros((N*2,3),np.float32); cm[:]=cmd; cm[1::2]=0  # robot1 stands
cmds=wp.array(cm,dtype=wp.vec3)
ph=[wp.zeros(2*N,dtype=float) for _ in range(2)]; cf=[wp.zeros(2*N,dtype=wp.vec3) for _ in range(2)]; ig=wp.zeros(2*N,dtype=wp.vec3)
tp=L.trot_params(par); dt=0.005
dbg=wp.zeros((2*N,4,9),dtype=float)
steps=int(T/dt); log=[]; tilt=[]
wp.launch(L.trot_controller,dim=2*N,inputs=[s0.body_q,s0.body_qd,s0.joint_q,s0.joint_qd,cmds,trunk,qst,dst,tp,0.0,ph[0],cf[0],ig],outputs=[c.joint_f,ph[1],cf[1],ig,dbg]); wp.synchronize(); t=time.time()
for k in range(steps):
    wp.launch(L.trot_controller,dim=2*N,inputs=[s0.body_q,s0.body_qd,s0.joint_q,s0.joint_qd,cmds,trunk,qst,dst,tp,dt,ph[0],cf[0],ig],outputs=[c.joint_f,ph[0],cf[0],ig,dbg])
    s.step(s0,s1,c,None,dt); s0,s1=s1,s0
    if k%10==0:
        qq=s0.body_q.numpy()[1,3:]; tilt.append(np.degrees(np.arccos(1-2*(qq[0]**2+qq[1]**2))))
    if k%40==0 or k in (101,102):
        bq=s0.body_q.numpy(); bqd=s0.body_qd.numpy(); log.append((k*dt,bq[1].copy(),bqd[1].copy(),bq[14].copy()))
el=time.time()-t
print('world-substeps/s', N*steps/el, 'max tilt deg', max(tilt), 'mean', np.mean(tilt))
for tt,a,v,r1 in log[:30:2]:
    print(f'{tt:.2f} rpy', np.round(np.degrees(R.from_quat(a[3:]).as_euler("xyz")),1), 'z', round(float(a[2]),3))
for tt,a,v,r1 in []:
    print(f"t={tt:.2f} r0 xyz=({a[0]:.3f},{a[1]:.3f},{a[2]:.3f}) quat={np.round(a[3:],3)} v={np.round(v[:3],3)} w={np.round(v[3:],2)} r1z={r1[2]:.3f}")
bq=s0.body_q.numpy().reshape(N,nb,7); bqd=s0.body_qd.numpy().reshape(N,nb,6)
ys=[R.from_quat(a[3:]).as_euler('xyz')[2] for _,a,_,_ in log]
vb=[R.from_quat(a[3:]).inv().apply(v[:3]) for _,a,v,_ in log]
n0=len(log)//5
print('mean base vel', np.mean(vb[n0:],0), 'mean wz', np.mean([v[5] for _,_,v,_ in log[n0:]]))
print('final trunk z', bq[:,1,2], 'x disp', bq[:,1,0]-off[:,0]+2.0)
