"""Lower bound on the peak altitude error at the downward ledge (docs/CONTROLLERS.md, section 6).

The 5 m/s linear model (``seavis_design.linearise``) with three flap integrators,
sampled at 50 Hz, starts at rest at the first point of the drop (x = 69.3 m)
and knows the whole seabed ahead (a preview no real controller has). A linear
program (``scipy.optimize.linprog``) finds the flap-rate sequence that keeps
pitch, flap angles and flap rates within their limits and minimises the
largest |altitude error| over the next 4 s. No controller can do better.

Run: .venv/bin/python docs/evidence/ledge_bound.py
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "components"))

import numpy as np, scipy.sparse as sp
from scipy.linalg import expm
from scipy.optimize import linprog
from seavis_core.units import DEG
from seavis_design.linearise import linearise
U=5.0; Ts=0.02; H=4.0; N=int(H/Ts)
d=np.genfromtxt(ROOT/'components'/'seavis_core'/'data'/'seabed_ledges.csv',delimiter=',',names=True)
t=np.arange(N+1)*Ts
s=np.interp(69.3+U*t, d['x_m'], d['seabed_depth_m'])-28.353
A,B=linearise(U)
M=np.zeros((12,12)); M[:6,:6]=A; M[:6,6:9]=B; M[6:9,9:12]=np.eye(3)
E=expm(M*Ts); F=E[:9,:9]; G=E[:9,9:12]
def bound(theta_max, rate_max, flap_max=20*DEG, sym=True):
    nx,nu=9,3
    # variables: X_1..X_N (9N), R_0..R_{N-1} (3N), gamma
    nX=nx*N; nR=nu*N; nv=nX+nR+1
    rows=[];cols=[];vals=[]; beq=np.zeros(nX)
    for k in range(N):
        # X_{k+1} - F X_k - G R_k = 0
        for i in range(nx):
            r=k*nx+i
            rows.append(r); cols.append(k*nx+i); vals.append(1.0)
            if k>0:
                for j in range(nx):
                    if F[i,j]!=0: rows.append(r); cols.append((k-1)*nx+j); vals.append(-F[i,j])
            for j in range(nu):
                if G[i,j]!=0: rows.append(r); cols.append(nX+k*nu+j); vals.append(-G[i,j])
    Aeq=sp.csr_matrix((vals,(rows,cols)),shape=(nX,nv))
    # |z_k - s_k| <= gamma  for k=1..N
    ri=[];ci=[];vi=[];b=[]
    r=0
    for k in range(1,N+1):
        zc=(k-1)*nx+0
        ri+= [r,r]; ci+=[zc,nv-1]; vi+=[1.0,-1.0]; b.append(s[k]); r+=1
        ri+= [r,r]; ci+=[zc,nv-1]; vi+=[-1.0,-1.0]; b.append(-s[k]); r+=1
    Aub=sp.csr_matrix((vi,(ri,ci)),shape=(r,nv))
    bounds=[]
    for k in range(N):
        for i in range(nx):
            if i==4 and theta_max is not None: bounds.append((-theta_max,theta_max))
            elif i in (6,7,8): bounds.append((-flap_max,flap_max))
            else: bounds.append((None,None))
    for k in range(N):
        for j in range(nu): bounds.append((-rate_max,rate_max) if rate_max is not None else (None,None))
    bounds.append((0,None))
    c=np.zeros(nv); c[-1]=1
    res=linprog(c,A_ub=Aub,b_ub=np.array(b),A_eq=Aeq,b_eq=beq,bounds=bounds,method='highs')
    if res.x is None: print("  status", res.status, res.message); return float("nan"), np.zeros((N,nx))
    X=res.x[:nX].reshape(N,nx)
    return res.fun, X
for th,rate,label in ((5*DEG,12*DEG,'|theta|<=5 deg, flap rate <=12 deg/s, |flap|<=20 deg'),
                      (5*DEG,None,'|theta|<=5 deg, flaps unlimited in rate'),
                      (10*DEG,12*DEG,'|theta|<=10 deg, 12 deg/s'),(5*DEG,24*DEG,'|theta|<=5 deg, 24 deg/s'),
                      (4.4*DEG,12*DEG,'|theta|<=4.4 deg, 12 deg/s')):
    g,X=bound(th,rate)
    print(f"{label}: min peak |e| = {g:.3f} m; max descent rate {np.max(X[:,1]):.3f} m/s, max |theta| {np.max(np.abs(X[:,4]))/DEG:.2f} deg, max|flap| {np.max(np.abs(X[:,6:9]))/DEG:.1f} deg")
