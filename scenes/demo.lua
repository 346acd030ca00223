-- rtpy's demo: spheres, a box and an inline mesh under two lights
-- (2015+ API: meshes from OBJ files, each transform composed on the left).
red    = gr.material({0.8, 0.15, 0.1}, {0.6, 0.6, 0.6}, 40)
blue   = gr.material({0.15, 0.3, 0.8}, {0.4, 0.4, 0.4}, 20)
stone  = gr.material({0.7, 0.65, 0.6}, {0.0, 0.0, 0.0}, 0)
gold   = gr.material({0.9, 0.7, 0.2}, {0.8, 0.8, 0.5}, 60)

root = gr.node('root')

floor = gr.mesh('floor', 'floor.obj')
floor:scale(12, 1, 12)
floor:set_material(stone)
root:add_child(floor)

ball = gr.sphere('ball')
ball:scale(1.2, 1.2, 1.2)
ball:translate(-1.6, 1.2, 0)
ball:set_material(red)
root:add_child(ball)

small = gr.nh_sphere('small', {1.9, 0.6, 1.4}, 0.6)
small:set_material(gold)
root:add_child(small)

block = gr.cube('block')
block:scale(1.4, 1.4, 1.4)
block:rotate('y', 30)
block:translate(1.0, 0, -1.2)
block:set_material(blue)
root:add_child(block)

tetra = gr.mesh('tetra', 'tetra.obj')
tetra:scale(1.3, 1.3, 1.3)
tetra:translate(-0.4, 0, 2.0)
tetra:set_material(gold)
root:add_child(tetra)

key  = gr.light({-6, 10, 8}, {0.9, 0.9, 0.85}, {1, 0, 0})
fill = gr.light({8, 4, 6}, {0.3, 0.3, 0.45}, {1, 0, 0})

gr.render(root, 'demo.png', 512, 384,
          {0, 3.2, 9}, {0, -0.3, -1}, {0, 1, 0}, 45,
          {0.25, 0.25, 0.3}, {key, fill})
