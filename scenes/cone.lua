-- gr.cone: x² + y² = z², 0 <= z <= 1, capped at z = 1. One standing on its cap
-- (apex up), one balanced on its apex (cap up), one lying on its side.
-- Modern (2015+) scene: M = T·M.
floor_m = gr.material({0.55, 0.55, 0.5}, {0.1, 0.1, 0.1}, 10)
purple  = gr.material({0.55, 0.2, 0.7}, {0.5, 0.5, 0.5}, 40)
yellow  = gr.material({0.85, 0.75, 0.15}, {0.5, 0.5, 0.5}, 40)
cyan    = gr.material({0.15, 0.6, 0.7}, {0.5, 0.5, 0.5}, 40)

root = gr.node('root')

floor = gr.cube('floor')
floor:scale(30, 1, 30)
floor:translate(-15, -1, -20)
floor:set_material(floor_m)
root:add_child(floor)

-- apex up: the cap (z = 1) on the floor; rotate +z to -y, lift by the height
up = gr.cone('up')
up:scale(0.8, 0.8, 2)
up:rotate('x', 90)
up:translate(-2.2, 2, -2)
up:set_material(purple)
root:add_child(up)

-- apex down, balanced on its tip at the floor, cap on top
down = gr.cone('down')
down:scale(0.9, 0.9, 1.6)
down:rotate('x', -90)
down:translate(0.3, 0, -1.5)
down:set_material(yellow)
root:add_child(down)

-- on its side, apex pointing left and toward the camera
side = gr.cone('side')
side:scale(0.6, 0.6, 1.8)
side:rotate('y', -120)
side:translate(2.8, 0.6, -0.4)
side:set_material(cyan)
root:add_child(side)

l1 = gr.light({-5, 8, 6}, {0.8, 0.8, 0.8}, {1, 0, 0})
l2 = gr.light({6, 4, 5}, {0.35, 0.35, 0.4}, {1, 0, 0})
gr.render(root, 'cone.png', 512, 512, {0, 3.4, 7.5}, {0, -0.38, -1}, {0, 1, 0}, 45,
          {0.25, 0.25, 0.25}, {l1, l2})
