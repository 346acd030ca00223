-- A glass sphere and a glass slab over a checked floor of boxes.
glass = gr.rr_material({0.0, 0.0, 0.0}, {0.95, 0.95, 0.95}, 120, 0.05, 0.9, 1.5)
dark  = gr.material({0.15, 0.15, 0.18}, {0, 0, 0}, 0)
light = gr.material({0.85, 0.85, 0.8}, {0, 0, 0}, 0)
red   = gr.material({0.8, 0.2, 0.1}, {0.4, 0.4, 0.4}, 30)

root = gr.node('root')
for i = -6, 5 do
  for j = -8, 3 do
    tile = gr.nh_box('tile', {i, -1, j}, 1)
    if (i + j) % 2 == 0 then tile:set_material(dark) else tile:set_material(light) end
    root:add_child(tile)
  end
end

ball = gr.nh_sphere('ball', {-1.2, 1.0, -1.0}, 1.0)
ball:set_material(glass)
root:add_child(ball)

slab = gr.cube('slab')
slab:scale(1.6, 1.8, 0.4)
slab:translate(1.0, 0.8, 0.2)
slab:set_material(glass)
root:add_child(slab)

behind = gr.nh_sphere('behind', {1.7, 0.9, -3}, 0.7)
behind:set_material(red)
root:add_child(behind)

key = gr.light({-4, 8, 6}, {0.9, 0.9, 0.9}, {1, 0, 0})
fill = gr.light({6, 3, 8}, {0.3, 0.3, 0.3}, {1, 0, 0})
gr.render(root, 'glass.png', 512, 384, {0, 2.6, 7}, {0, -0.3, -1}, {0, 1, 0}, 45,
          {0.3, 0.3, 0.3}, {key, fill})
