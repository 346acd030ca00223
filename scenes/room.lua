-- A room lit by a square plane light in its ceiling: soft shadows (-s N).
wall  = gr.material({0.7, 0.7, 0.68}, {0, 0, 0}, 0)
red   = gr.material({0.7, 0.15, 0.1}, {0, 0, 0}, 0)
green = gr.material({0.15, 0.6, 0.2}, {0, 0, 0}, 0)
box_m = gr.material({0.6, 0.55, 0.4}, {0.2, 0.2, 0.2}, 20)
ball_m = gr.material({0.2, 0.3, 0.8}, {0.5, 0.5, 0.5}, 50)

root = gr.node('room')
function slab(name, corner, size, m)
  local b = gr.cube(name)
  b:scale(size[1], size[2], size[3])
  b:translate(corner[1], corner[2], corner[3])
  b:set_material(m)
  root:add_child(b)
end
slab('floor',   {-5, -1, -5},  {10, 1, 10}, wall)
slab('ceiling', {-5, 6, -5},   {10, 1, 10}, wall)
slab('back',    {-5, 0, -6},   {10, 6, 1},  wall)
slab('left',    {-6, 0, -5},   {1, 6, 10},  red)
slab('right',   {5, 0, -5},    {1, 6, 10},  green)

block = gr.cube('block')
block:scale(1.6, 2.4, 1.6)
block:rotate('y', 25)
block:translate(-2.0, 0, -2.0)
block:set_material(box_m)
root:add_child(block)

ball = gr.nh_sphere('ball', {1.8, 1.1, -0.5}, 1.1)
ball:set_material(ball_m)
root:add_child(ball)

lamp = gr.planelight({-1, 5.99, -1}, {1, 5.99, -1}, {-1, 5.99, 1}, {1.0, 0.95, 0.85}, {1, 0, 0.01})
gr.render(root, 'room.png', 512, 512, {0, 3, 13}, {0, -0.05, -1}, {0, 1, 0}, 42,
          {0.15, 0.15, 0.15}, {lamp})
