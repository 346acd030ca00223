-- gr.plane: y = 0 for -1 <= x, z <= 1, two-sided. A floor and a back wall made of
-- planes, a tilted panel, and a sphere to cast shadows on them.
-- Modern (2015+) scene: M = T·M.
floor_m = gr.material({0.6, 0.6, 0.55}, {0.1, 0.1, 0.1}, 10)
wall_m  = gr.material({0.7, 0.5, 0.35}, {0.0, 0.0, 0.0}, 0)
panel_m = gr.material({0.2, 0.5, 0.8}, {0.4, 0.4, 0.4}, 30)
ball_m  = gr.material({0.8, 0.2, 0.2}, {0.6, 0.6, 0.6}, 60)

root = gr.node('root')

floor = gr.plane('floor')
floor:scale(6, 1, 6)
floor:translate(0, 0, -2)
floor:set_material(floor_m)
root:add_child(floor)

wall = gr.plane('wall')
wall:scale(6, 1, 2.5)
wall:rotate('x', 90)
wall:translate(0, 2.5, -8)
wall:set_material(wall_m)
root:add_child(wall)

-- a square panel held above the floor, tilted toward the camera; it shadows the
-- floor (planes are two-sided: the shadow ray meets its underside)
panel = gr.plane('panel')
panel:scale(0.9, 1, 0.9)
panel:rotate('x', 35)
panel:rotate('y', 25)
panel:translate(1.8, 1.6, -1)
panel:set_material(panel_m)
root:add_child(panel)

ball = gr.sphere('ball')
ball:scale(0.7, 0.7, 0.7)
ball:translate(-1.3, 0.7, -1.5)
ball:set_material(ball_m)
root:add_child(ball)

l1 = gr.light({-4, 7, 5}, {0.8, 0.8, 0.8}, {1, 0, 0})
l2 = gr.light({5, 3, 4}, {0.35, 0.35, 0.4}, {1, 0, 0})
gr.render(root, 'plane.png', 512, 512, {0, 3.4, 7.5}, {0, -0.38, -1}, {0, 1, 0}, 45,
          {0.25, 0.25, 0.25}, {l1, l2})
