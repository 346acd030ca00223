-- gr.cylinder: a straight cylinder, a truncated cone (base 0.9, top 0.4) and a
-- flared one lying on its side, over a floor. Modern (2015+) scene: M = T·M.
floor_m = gr.material({0.55, 0.55, 0.5}, {0.1, 0.1, 0.1}, 10)
blue    = gr.material({0.2, 0.35, 0.8}, {0.5, 0.5, 0.5}, 40)
orange  = gr.material({0.85, 0.45, 0.1}, {0.5, 0.5, 0.5}, 40)
green   = gr.material({0.2, 0.65, 0.25}, {0.5, 0.5, 0.5}, 40)

root = gr.node('root')

floor = gr.cube('floor')
floor:scale(30, 1, 30)
floor:translate(-15, -1, -20)
floor:set_material(floor_m)
root:add_child(floor)

-- a plain cylinder standing on the floor (its +z axis turned to +y)
post = gr.cylinder('post', 0.6, 0.6, 2.2)
post:rotate('x', -90)
post:translate(-2.0, 0, -2)
post:set_material(blue)
root:add_child(post)

-- a truncated cone, wide at the bottom
frustum = gr.cylinder('frustum', 0.9, 0.4, 1.5)
frustum:rotate('x', -90)
frustum:translate(0.2, 0, -1.2)
frustum:set_material(orange)
root:add_child(frustum)

-- lying on its side across the view, flaring to the left
horn = gr.cylinder('horn', 0.3, 0.7, 2.0)
horn:rotate('y', -110)
horn:translate(3.0, 0.7, -0.8)
horn:set_material(green)
root:add_child(horn)

l1 = gr.light({-5, 8, 6}, {0.8, 0.8, 0.8}, {1, 0, 0})
l2 = gr.light({6, 4, 5}, {0.35, 0.35, 0.4}, {1, 0, 0})
gr.render(root, 'cylinder.png', 512, 512, {0, 3.4, 7.5}, {0, -0.38, -1}, {0, 1, 0}, 45,
          {0.25, 0.25, 0.25}, {l1, l2})
