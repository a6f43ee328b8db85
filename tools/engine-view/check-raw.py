#!/usr/bin/env python3
"""Check render.mjs's float output against the light map, on the CPU, independently of three.js.

    python3 check-raw.py BAKE_DIR/scene.glb OUT.json [--pixels 400]

For random pixels: cast the glTF camera's ray, hit the scene's triangles, interpolate
TEXCOORD_1, sample the MOZ_lightmap texture bilinearly (each texel sRGB-decoded, then filtered,
as the GPU does with SRGB8), and predict the radiance albedo * E / pi with E = texel * intensity.
Prints the median and 5-95 % range of rendered/predicted. With --material lambert the median
should be 1 within about 0.1 %; MeshStandardMaterial ('standard') reads 1.5-4 % low (Fresnel).
Needs numpy and pillow. Handles what kiln writes: one camera node, mesh nodes without
transforms, constant base colours (no baseColorTexture), PNG light maps in the GLB's buffer.
"""
import json, struct, sys, io, base64, math
import numpy as np
from PIL import Image
import argparse
ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
ap.add_argument('glb'); ap.add_argument('raw'); ap.add_argument('--pixels', type=int, default=400)
args = ap.parse_args()
glbp, rawp = args.glb, args.raw
d = open(glbp,'rb').read()
l = struct.unpack('<I', d[12:16])[0]
j = json.loads(d[20:20+l])
bin_off = 20 + l + 8
B = d[bin_off:]
def acc(i):
    a = j['accessors'][i]; bv = j['bufferViews'][a['bufferView']]
    n = {'SCALAR':1,'VEC2':2,'VEC3':3,'VEC4':4}[a['type']]
    dt = {5126:np.float32,5125:np.uint32,5123:np.uint16}[a['componentType']]
    off = bv.get('byteOffset',0)+a.get('byteOffset',0)
    arr = np.frombuffer(B, dt, a['count']*n, off)
    return arr.reshape(a['count'], n) if n>1 else arr
def texture(index):
    img = j['images'][j['textures'][index]['source']]; bv = j['bufferViews'][img['bufferView']]
    png = Image.open(io.BytesIO(B[bv.get('byteOffset',0):bv.get('byteOffset',0)+bv['byteLength']])).convert('RGB')
    lm = np.asarray(png).astype(np.float64)/255
    return np.where(lm<=0.04045, lm/12.92, ((lm+0.055)/1.055)**2.4)
def sample(lm, u, v):
    H, W = lm.shape[:2]
    x = u*W-0.5; y = v*H-0.5
    x0 = int(math.floor(x)); y0 = int(math.floor(y)); fx = x-x0; fy = y-y0
    c = lambda xx, yy: lm[min(max(yy,0),H-1), min(max(xx,0),W-1)]
    return (c(x0,y0)*(1-fx)*(1-fy)+c(x0+1,y0)*fx*(1-fy)+c(x0,y0+1)*(1-fx)*fy+c(x0+1,y0+1)*fx*fy)
raw = json.load(open(rawp)); w, h = raw['width'], raw['height']
# Only light-mapped meshes are traced (occluders without MOZ_lightmap are not seen).
img = np.frombuffer(base64.b64decode(raw['data']), np.float32).reshape(h, w, 3)
cam = [n for n in j['nodes'] if 'camera' in n][0]
qx,qy,qz,qw = cam.get('rotation',[0,0,0,1]); t = np.array(cam['translation'])
R = np.array([[1-2*(qy*qy+qz*qz), 2*(qx*qy-qz*qw), 2*(qx*qz+qy*qw)],
              [2*(qx*qy+qz*qw), 1-2*(qx*qx+qz*qz), 2*(qy*qz-qx*qw)],
              [2*(qx*qz-qy*qw), 2*(qy*qz+qx*qw), 1-2*(qx*qx+qy*qy)]])
yfov = j['cameras'][0]['perspective']['yfov']; th = math.tan(yfov/2)
tris = []
for ni, n in enumerate(j['nodes']):
    if 'mesh' not in n: continue
    if any(key in n for key in ('matrix','translation','rotation','scale','children')):
        sys.exit(f"node {n.get('name', ni)} has a transform or children: not handled")
    for p in j['meshes'][n['mesh']]['primitives']:
        P = acc(p['attributes']['POSITION']).astype(np.float64); U = acc(p['attributes']['TEXCOORD_1']).astype(np.float64)
        I = acc(p['indices']).reshape(-1,3)
        mat = j['materials'][p['material']]; alb = np.array(mat['pbrMetallicRoughness']['baseColorFactor'][:3])
        ext = mat.get('extensions', {}).get('MOZ_lightmap')
        if ext is None: continue
        lmtex = texture(ext['index']); k = ext.get('intensity', 1.0)
        for a,b,c in I: tris.append((n['name'], P[a],P[b],P[c],U[a],U[b],U[c],alb,(lmtex,k)))
def trace(px, py):
    ndc_x = (px+0.5)/w*2-1; ndc_y = 1-(py+0.5)/h*2
    dvec = R @ np.array([ndc_x*th*w/h, ndc_y*th, -1.0]); dvec /= np.linalg.norm(dvec)
    best = None
    for name,A,Bv,C,ua,ub,uc,alb,k in tris:
        e1 = Bv-A; e2 = C-A; pv = np.cross(dvec,e2); det = e1@pv
        if abs(det) < 1e-12: continue
        tv = t-A; u = (tv@pv)/det; qv = np.cross(tv,e1); v = (dvec@qv)/det; tt = (e2@qv)/det
        if u<0 or v<0 or u+v>1 or tt<=1e-6: continue
        if best is None or tt < best[0]: best = (tt, name, (1-u-v)*ua+u*ub+v*uc, alb, k)
    return best
rng = np.random.default_rng(1); rel = []; rows = []
for _ in range(args.pixels):
    px, py = int(rng.integers(0,w)), int(rng.integers(0,h))
    b = trace(px, py)
    if b is None or b[1]=='light': continue
    _, name, uv, alb, (lmtex, k) = b
    pred = alb*sample(lmtex, uv[0], uv[1])*k/math.pi
    if pred.sum() <= 0: continue
    got = img[py, px]
    r = got.sum()/pred.sum()
    rel.append(r); rows.append((name, px, py, pred.sum(), got.sum(), r))
rel = np.array(rel)
print(f'{len(rel)} pixels: rendered/predicted median {np.median(rel):.5f}, '
      f'5-95 % {np.percentile(rel,5):.5f}..{np.percentile(rel,95):.5f}')
for name, px, py, p, g, r in sorted(rows, key=lambda r: abs(r[5]-1))[-3:]:
    print(f'  worst: {name} pixel ({px},{py}) predicted {p:.5g} rendered {g:.5g} ratio {r:.4f}')
