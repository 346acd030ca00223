-- Textures and bump maps (the manual's §3.6-3.7): a brick wall with a bump map, a
-- marble ball, a wooden post, an orange whose peel is a noise bump map, a tile of
-- gr.fullmesh with the brick image repeated by its uvs, over a checkerboard floor.
-- bricks.png and bricks-height.png are drawn by make_textures.py beside this file.
bricks = gr.bitmap_texture('bricks.png')
bricks_height = gr.bitmap_texture('bricks-height.png')

wall_m = gr.material({1, 1, 1}, {0.1, 0.1, 0.1}, 10)
wall_m:set_texture(bricks)
wall_m:set_bump(bricks_height)

floor_m = gr.material({1, 1, 1}, {0, 0, 0}, 0)
floor_m:set_texture(gr.checkerboard_texture({0.85, 0.85, 0.8}, {0.25, 0.27, 0.3}, 'w', 0.5))

marble_m = gr.material({1, 1, 1}, {0.6, 0.6, 0.6}, 80)
marble_m:set_texture(gr.marble_texture({0.95, 0.95, 0.92}, {0.6, 0.62, 0.65},
                                       {0.15, 0.15, 0.2}, 'l', 2.5, 1.5, 6))

wood_m = gr.material({1, 1, 1}, {0.2, 0.2, 0.2}, 15)
wood_m:set_texture(gr.woodgrain_texture({0.72, 0.5, 0.28}, {0.42, 0.25, 0.1}, 'l', 0.6))

orange_m = gr.material({0.95, 0.45, 0.05}, {0.5, 0.45, 0.4}, 40)
orange_m:set_bump(gr.simplenoise_texture({0.012, 0.012, 0.012}, {0, 0, 0}, 'l', 18))

tile_m = gr.material({1, 1, 1}, {0.2, 0.2, 0.2}, 20)
tile_m:set_texture(bricks)

root = gr.node('root')

floor = gr.plane('floor')
floor:scale(12, 1, 12)
floor:translate(0, -1, -3)
floor:set_material(floor_m)
root:add_child(floor)

wall = gr.cube('wall')
wall:translate(-0.5, 0, -0.5)
wall:scale(3.2, 3.2, 0.3)
wall:translate(-1.2, -1, -3)
wall:set_material(wall_m)
root:add_child(wall)

ball = gr.nh_sphere('ball', {-1.6, -0.2, 0.2}, 0.8)
ball:set_material(marble_m)
root:add_child(ball)

post = gr.cylinder('post', 0.35, 0.35, 1.8)
post:rotate('x', -90)
post:translate(1.9, -1, -1.6)
post:set_material(wood_m)
root:add_child(post)

orange = gr.nh_sphere('orange', {0.4, -0.45, 0.6}, 0.55)
orange:set_material(orange_m)
root:add_child(orange)

-- a tile leaning on the post: one quad, the image twice across and twice up
tile = gr.fullmesh('tile', false,
  {{0, 0, 0}, {1.4, 0, 0}, {1.4, 1.4, 0}, {0, 1.4, 0}},
  {{0, 0}, {2, 0}, {2, 2}, {0, 2}},
  {},
  {{0, 1, 2, 3}}, {{0, 1, 2, 3}}, {})
tile:rotate('x', -15)
tile:rotate('y', -30)
tile:translate(1.6, -1, 0.1)
tile:set_material(tile_m)
root:add_child(tile)

sun = gr.light({4, 6, 7}, {0.85, 0.85, 0.85}, {1, 0, 0})
gr.render(root, 'textures.png', 512, 320, {0, 1.6, 7}, {0, -1.9, -7}, {0, 1, 0}, 45,
          {0.35, 0.35, 0.35}, {sun})
