import torch, math, json, sys, collections, statistics as st
t=torch.load(sys.argv[1]); rows=json.load(open(sys.argv[2]))['rows']
o,r=t['obj'],t['robot']; g=torch.gather(t['goal_pos'],1,t['goal_index'].long().view(-1,1,1).expand(-1,1,2))[:,0]
devs=[]; starts=[]
for x in rows:
  e=x['env']; s0=x['push_start']
  if s0<0: continue
  starts.append(s0)
  axis=math.remainder((r[s0,e,:,2].mean()-o[s0,e,2]).item(), 2*math.pi)
  best=0
  for s in range(s0, 1000, 10):
    if not torch.isfinite(o[s,e,0]): break
    if (o[s,e,:2]-g[e]).norm().item()<0.9: break
    los=math.atan2(g[e,1]-o[s,e,1], g[e,0]-o[s,e,0])
    dv=math.remainder(o[s,e,2].item()+axis-los, 2*math.pi)
    if abs(dv)>abs(best): best=dv
  devs.append(math.degrees(best))
print('CCW share', sum(d>0 for d in devs)/len(devs), 'median |dev|', st.median(abs(d) for d in devs), 'median push start', st.median(starts))
