# Recomputes, at 40 significant digits (mpmath), the posterior std of the test points of
# gp_matern52_sklearn.json that duplicate a training point (std < 1e-3), for the constants of
# tests/gp_vectors.rs::reference_std_at_duplicates_matches_the_exact_posterior.
# Run from the repository root: python3 tests/data/exact_duplicate_std.py (a few minutes).
import json, mpmath as mp
mp.mp.dps = 40
d=json.load(open('tests/data/gp_matern52_sklearn.json'))
for ci,c in enumerate(d['cases']):
    X=[[mp.mpf(v) for v in r] for r in c['X']]; y=[mp.mpf(v) for v in c['y']]
    n=len(X); l=mp.mpf(c['length_scale']); a=mp.mpf(c['alpha'])
    def k(p,q):
        r=mp.sqrt(sum((pi-qi)**2 for pi,qi in zip(p,q)))
        s=mp.sqrt(5)*r/l
        return (1+s+s*s/3)*mp.e**(-s)
    ym=sum(y)/n; ys=mp.sqrt(sum((t-ym)**2 for t in y)/n)
    yn=[(t-ym)/ys for t in y]
    K=mp.matrix(n,n)
    for i in range(n):
        for j in range(n):
            K[i,j]=k(X[i],X[j])+(a if i==j else 0)
    Kinv=K**-1
    w=Kinv*mp.matrix(yn)
    for j,t in enumerate(c['test'][:20]):
        T=[mp.mpf(v) for v in t]
        kv=mp.matrix([k(T,xi) for xi in X])
        mean=(kv.T*w)[0]*ys+ym
        var=1-(kv.T*Kinv*kv)[0]
        std=mp.sqrt(var)*ys
        sk=c['std'][j]
        if float(std) < 1e-3:
            print(ci,j,'exact std',mp.nstr(std,17),'sk',sk,'rel',float((std-sk)/std), 'dup', any(t==list(map(float,xi)) for xi in c['X']))
