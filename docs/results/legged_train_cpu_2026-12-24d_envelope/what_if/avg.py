"""Average the network weights of checkpoints (same run): python3 avg.py OUT.pt CKPT [CKPT ...]. Float tensors averaged
(the observation normalisers' running statistics too); integer entries (counts) from the last; payload of the last."""
import sys
import torch
out, paths = sys.argv[1], sys.argv[2:]
payloads = [torch.load(p, map_location="cpu", weights_only=False) for p in paths]
last = payloads[-1]
avg = {}
for k, v in last["model"].items():
    if torch.is_floating_point(v):
        avg[k] = torch.stack([p["model"][k].float() for p in payloads]).mean(0).to(v.dtype)
    else:
        avg[k] = v
last = dict(last); last["model"] = avg
for k in ("optimizer", "rng", "rank_rng"):
    last.pop(k, None)
torch.save(last, out)
print(out, len(paths))
