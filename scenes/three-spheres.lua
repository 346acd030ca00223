-- Three 0.6-reflective spheres over a floor, two point lights: render with -d 3.
-- (The reflective-spheres scene of the POV-Ray comparison in benchmarks/.)
floor_m = gr.material({0.6, 0.6, 0.55}, {0.0, 0.0, 0.0}, 0)
red   = gr.rr_material({0.7, 0.1, 0.1}, {0.8, 0.8, 0.8}, 50, 0.6, 0.0, 1.0)
green = gr.rr_material({0.1, 0.6, 0.2}, {0.8, 0.8, 0.8}, 50, 0.6, 0.0, 1.0)
blue  = gr.rr_material({0.1, 0.2, 0.7}, {0.8, 0.8, 0.8}, 50, 0.6, 0.0, 1.0)

root = gr.node('root')
ground = gr.cube('ground')
ground:scale(40, 1, 40)
ground:translate(-20, -1, -30)
ground:set_material(floor_m)
root:add_child(ground)

for i, spec in ipairs({{-2.2, red}, {0, green}, {2.2, blue}}) do
  local s = gr.nh_sphere('s' .. i, {spec[1], 1, -2 - i % 2}, 1)
  s:set_material(spec[2])
  root:add_child(s)
end

l1 = gr.light({-6, 8, 6}, {0.8, 0.8, 0.8}, {1, 0, 0})
l2 = gr.light({6, 5, 4}, {0.4, 0.4, 0.5}, {1, 0, 0})
gr.render(root, 'three-spheres.png', 512, 512, {0, 2.5, 7}, {0, -0.25, -1}, {0, 1, 0}, 45,
          {0.2, 0.2, 0.2}, {l1, l2})
