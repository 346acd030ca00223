-- gr.torus: three tori (tube/major 0.25, 0.5, 0.08) over a floor, two lights.
-- Modern (2015+) scene: scale before translate (M = T·M).
floor_m = gr.material({0.55, 0.55, 0.5}, {0.1, 0.1, 0.1}, 10)
gold    = gr.material({0.8, 0.6, 0.2}, {0.6, 0.6, 0.5}, 60)
teal    = gr.material({0.1, 0.55, 0.55}, {0.5, 0.5, 0.5}, 40)
red     = gr.material({0.75, 0.15, 0.1}, {0.5, 0.5, 0.5}, 40)

root = gr.node('root')

floor = gr.cube('floor')
floor:scale(30, 1, 30)
floor:translate(-15, -1, -20)
floor:set_material(floor_m)
root:add_child(floor)

-- lying flat on the floor (its axis turned from z to y)
flat = gr.torus('flat', 0.25, 1)
flat:rotate('x', 90)
flat:translate(-2.2, 0.25, -1)
flat:set_material(gold)
root:add_child(flat)

-- standing upright, facing the camera at an angle
standing = gr.torus('standing', 0.4, 0.8)
standing:rotate('y', 30)
standing:translate(0.4, 1.2, -2.5)
standing:set_material(teal)
root:add_child(standing)

-- a thin ring, tilted
ring = gr.torus('ring', 0.06, 0.9)
ring:rotate('x', 60)
ring:translate(2.1, 1.1, -0.8)
ring:set_material(red)
root:add_child(ring)

l1 = gr.light({-5, 8, 6}, {0.8, 0.8, 0.8}, {1, 0, 0})
l2 = gr.light({6, 4, 5}, {0.35, 0.35, 0.4}, {1, 0, 0})
gr.render(root, 'torus.png', 512, 512, {0, 3.4, 7.5}, {0, -0.38, -1}, {0, 1, 0}, 45,
          {0.25, 0.25, 0.25}, {l1, l2})
