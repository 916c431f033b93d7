"""Regenerate the example structure files of this folder: ``python examples/generate.py``.

Each example is built with the simulator's own placement operators, so the files stay consistent
with the lattice conventions; ``drystone check examples/*.json`` prints their verdicts.
"""
import json
from drystone.sim import *
H=catalogue('hexagon'); LH=catalogue('linkh')
def tri2(gap, W=15, Hh=10, **ph):
    return Structure.empty(W,Hh,Physics(**ph)).add_ground([(5,0,1)]).add_ground([(5+gap+1,0,1)])
def dump(name, s, note):
    d=structure_to_dict(s)
    # compact, readable JSON: one cell list per line
    txt=json.dumps(d)
    lines=['{"format": "drystone.structure/1",', f' "grid": {json.dumps(d["grid"])},', f' "physics": {json.dumps(d["physics"])},', ' "grounds": [']
    lines+=[ '  '+json.dumps(g)+(',' if i<len(d['grounds'])-1 else '') for i,g in enumerate(d['grounds'])]
    lines+=[' ],',' "blocks": [']
    lines+=[ '  '+json.dumps(b)+(',' if i<len(d['blocks'])-1 else '') for i,b in enumerate(d['blocks'])]
    lines+=[' ]}']
    open(f'examples/{name}.json','w').write('\n'.join(lines)+'\n')
    print(name, note)
# stable 3-hexagon arch across gap 2: pillar on each triangle, keystone on top
s=tri2(2)
s=s.place(H,(5,0)).structure.place(H,(8,0)).structure.place(H,(6,1)).structure
dump('arch-hexagons-gap2', s, 'stable, connected')
# stable arch across gap 3: linkh, hexagon, linkh (built right to left, each against the last)
s=tri2(3)
s=s.place(LH,(8,0)).structure
s=s.place(H,(7,0)).structure
s=s.place(LH,(5,0)).structure
dump('arch-links-gap3', s, 'stable')
# the thesis's 3-hexagon arch across gap 3: right triangle, k=5, k=1; stands only while robot 0 holds block 2
s=tri2(3)
s=s.place_relative(1,0,H,0,0).structure
s=s.place_relative(2,0,H,0,5).structure
s=s.place_relative(3,0,H,0,1,held_by=0).structure
dump('arch-hexagons-gap3-held', s, 'stable with robot')
# cantilever: a hexagon at the upper right of a hexagon; robot 0 holds it
s=Structure.empty(15,10).add_ground([(6,0,1)])
s=s.place_relative(0,0,H,0,0).structure
c=s.place_relative(1,0,H,0,4,held_by=0).structure
dump('cantilever-held', c, 'stable, robot Fy 6')
dump('cantilever-released', c.release(0), 'unstable')
# colliding pair
d={"format":"drystone.structure/1","grid":[15,10],"grounds":[{"cells":[[6,0,1]]}],
   "blocks":[{"shape":"hexagon","cells":[[6,0,0],[6,1,1],[6,1,0],[5,2,1],[5,1,0],[5,1,1]]},
             {"shape":"hexagon","cells":[[7,0,0],[7,1,1],[7,1,0],[6,2,1],[6,1,0],[6,1,1]]}]}
open('examples/colliding-pair.json','w').write(json.dumps(d, indent=1)+'\n')
