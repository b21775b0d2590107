"""On the GPU: the device path of largest_component (label propagation) against scipy's labelling, on random masks
and on the 224 x 224 maps' size (200 views, as 100 environments x 2 robots), with the time of each. Prints one JSON line."""
import json, time
import torch
from colf_mb.perception.localize import _largest_component_propagate, _largest_component_scipy

gen = torch.Generator().manual_seed(0)
equal = []
for density in (1.0, 0.7, 0.55, 0.5, 0.4, 0.1, 0.005):
    mask = torch.rand(30, 24, 32, generator=gen) < density
    equal.append(bool(torch.equal(_largest_component_propagate(mask.cuda()).cpu(), _largest_component_scipy(mask))))
big = torch.zeros(200, 224, 224, dtype=torch.bool)
big[:, 50:90, 30:60] = True
big[:, 100:140, 150:170] = True
big |= torch.rand(200, 224, 224, generator=gen) < 0.002
times = {}
for name, fn, m in (("propagate_cuda", _largest_component_propagate, big.cuda()), ("scipy_cpu", _largest_component_scipy, big)):
    fn(m)
    torch.cuda.synchronize()
    t = time.perf_counter()
    for _ in range(5):
        out = fn(m)
    torch.cuda.synchronize()
    times[name] = (time.perf_counter() - t) / 5
equal.append(bool(torch.equal(_largest_component_propagate(big.cuda()).cpu(), _largest_component_scipy(big))))
print(json.dumps({"equal": equal, "seconds_per_call_200_views_224": times, "device": torch.cuda.get_device_name(0)}))
