-- A glass sphere (ior 1.5) and a diffuse sphere under a plane light and a point
-- light: render with -d 3 -s 4. (The glass scene of the POV-Ray comparison.)
floor_m = gr.material({0.7, 0.7, 0.7}, {0.0, 0.0, 0.0}, 0)
glass   = gr.rr_material({0.0, 0.0, 0.0}, {0.9, 0.9, 0.9}, 100, 0.1, 0.9, 1.5)
clay    = gr.material({0.8, 0.4, 0.2}, {0.2, 0.2, 0.2}, 10)

root = gr.node('root')
ground = gr.cube('ground')
ground:scale(40, 1, 40)
ground:translate(-20, -1, -30)
ground:set_material(floor_m)
root:add_child(ground)

g = gr.nh_sphere('glass', {-1.1, 1, -1}, 1)
g:set_material(glass)
root:add_child(g)
c = gr.nh_sphere('clay', {1.3, 1, -2.5}, 1)
c:set_material(clay)
root:add_child(c)

lamp = gr.planelight({-2, 6, -2}, {0, 6, -2}, {-2, 6, 0}, {0.7, 0.7, 0.7}, {1, 0, 0})
point = gr.light({5, 4, 5}, {0.4, 0.4, 0.4}, {1, 0, 0})
gr.render(root, 'glass-area-light.png', 512, 512, {0, 2.5, 7}, {0, -0.25, -1}, {0, 1, 0}, 45,
          {0.2, 0.2, 0.2}, {lamp, point})
