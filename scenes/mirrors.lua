-- Two mirrors facing each other with a red and a gold ball between them: each
-- extra bounce of -d adds one more reflection of the reflections.
mirror = gr.rr_material({0.05, 0.05, 0.06}, {0.9, 0.9, 0.9}, 80, 0.9, 0.0, 1.0)
red    = gr.material({0.8, 0.15, 0.1}, {0.5, 0.5, 0.5}, 30)
gold   = gr.material({0.9, 0.7, 0.2}, {0.6, 0.6, 0.4}, 40)
floor  = gr.material({0.55, 0.55, 0.6}, {0, 0, 0}, 0)

root = gr.node('root')

ground = gr.cube('ground')
ground:scale(30, 1, 30)
ground:translate(-15, -1, -15)
ground:set_material(floor)
root:add_child(ground)

left = gr.cube('left')
left:scale(0.2, 4, 8)
left:translate(-3.2, 0, -4)
left:set_material(mirror)
root:add_child(left)

right = gr.cube('right')
right:scale(0.2, 4, 8)
right:translate(3.0, 0, -4)
right:set_material(mirror)
root:add_child(right)

ball = gr.nh_sphere('ball', {-0.8, 0.8, 0}, 0.8)
ball:set_material(red)
root:add_child(ball)

ball2 = gr.nh_sphere('ball2', {1.0, 0.5, 1.0}, 0.5)
ball2:set_material(gold)
root:add_child(ball2)

key = gr.light({0, 8, 6}, {0.9, 0.9, 0.9}, {1, 0, 0})
gr.render(root, 'mirrors.png', 512, 384, {2.2, 1.6, 3.2}, {-1, -0.12, -0.55}, {0, 1, 0}, 50,
          {0.2, 0.2, 0.25}, {key})
