import json, sys, math
def gains(f):
    out = {}
    for l in open(f):
        r = json.loads(l); p = r['measured']['plain']
        out[r["seed"]] = sum(p[39:49]) / 10 - p[0]
    return out
a, b = gains(sys.argv[1]), gains(sys.argv[2])
seeds = sorted(set(a) & set(b))
d = [b[s] - a[s] for s in seeds]
n = len(d); m = sum(d) / n; se = math.sqrt(sum((x - m) ** 2 for x in d) / (n - 1) / n)
ma = sum(a[s] for s in seeds)/n; mb = sum(b[s] for s in seeds)/n
print(f"n={n} A={ma:+.3f} B={mb:+.3f} paired B-A = {m:+.3f} ± {se:.3f} SE; B>A in {sum(x>0 for x in d)} seeds")
