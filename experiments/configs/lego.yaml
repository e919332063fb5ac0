# Vanilla 3DGS on the NeRF-synthetic lego scene (400x400, 100 train / 200 test views):
#   build/supergseg fit-gaussians --data ../shared/data/lego --out runs/lego --config experiments/configs/lego.yaml
# 3DGS's own settings for NeRF-synthetic scenes: white background, 100k random initial points in
# [-1.3, 1.3]^3 (the scene has no seed points), 30k iterations with densification to 15k.
scene:
  background: [1, 1, 1]

gaussians:
  iterations: 30000
  sh_degree: 3
  random_init_points: 100000
