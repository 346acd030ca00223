-- Constructive solid geometry (gr.csg): a die with drilled pips, a ball with a bite
-- taken out, a glass lens, a ring cut in half, a disc from a plane, over a floor.
ivory = gr.material({0.85, 0.82, 0.72}, {0.4, 0.4, 0.4}, 40)
red   = gr.material({0.8, 0.15, 0.1}, {0.5, 0.5, 0.5}, 60)
blue  = gr.material({0.15, 0.3, 0.8}, {0.5, 0.5, 0.5}, 60)
gold  = gr.material({0.8, 0.6, 0.2}, {0.6, 0.5, 0.3}, 80)
glass = gr.rr_material({0.0, 0.0, 0.0}, {0.9, 0.9, 0.9}, 120, 0.1, 0.85, 1.5)
floor = gr.material({0.45, 0.5, 0.45}, {0, 0, 0}, 0)

root = gr.node('root')

ground = gr.cube('ground')
ground:scale(14, 0.2, 12)
ground:translate(-7, -1.2, -9)
ground:set_material(floor)
root:add_child(ground)

-- a rounded die: a cube intersected with a ball, minus a cylinder along each axis
cube = gr.cube('cube')
cube:translate(-0.5, -0.5, -0.5)
round = gr.sphere('round')
round:scale(0.68, 0.68, 0.68)
body = gr.csg('body', 'i', cube, round)
function drill(name, axis)
  local c = gr.cylinder(name, 0.22, 0.22, 2)
  c:translate(0, 0, -1)
  if axis == 'x' then c:rotate('y', 90) elseif axis == 'y' then c:rotate('x', 90) end
  return c
end
die = gr.csg('die', 'd', body,
             gr.csg('drills', 'u', drill('dx', 'x'), gr.csg('dyz', 'u', drill('dy', 'y'), drill('dz', 'z'))))
die:set_material(ivory)
die:rotate('y', 30)
die:translate(-3.2, -0.5, -1.0)
root:add_child(die)

-- a red ball with a bite taken by a blue cube: the bite's faces are the ball's red
ball = gr.sphere('ball')
ball:set_material(red)
biter = gr.cube('biter')
biter:set_material(blue)
bitten = gr.csg('bitten', 'd', ball, biter)
bitten:scale(0.9, 0.9, 0.9)
bitten:rotate('y', 20)
bitten:translate(-0.9, -0.1, -2.2)
root:add_child(bitten)

-- a glass lens: two balls' overlap
left = gr.sphere('left')
left:translate(0, 0, -0.75)
right = gr.sphere('right')
right:translate(0, 0, 0.75)
lens = gr.csg('lens', 'i', left, right)
lens:set_material(glass)
lens:scale(1.1, 1.1, 1.1)
lens:rotate('y', -65)
lens:translate(1.2, 0.1, 0.2)
root:add_child(lens)

-- a golden ring, half of it cut away by a box
ring = gr.torus('ring', 0.22, 0.8)
half = gr.cube('half')
half:scale(1.5, 3, 1)
half:translate(0, -1.5, -0.5)
arc = gr.csg('arc', 'd', ring, half)
arc:set_material(gold)
arc:rotate('x', -90)
arc:rotate('y', 60)
arc:translate(3.3, -0.78, -1.8)
root:add_child(arc)

-- a plane is a sheet of no thickness: its part inside a ball is a disc
sheet = gr.plane('sheet')
sheet:scale(2, 1, 2)
disc = gr.csg('disc', 'i', sheet, gr.sphere('within'))
disc:set_material(blue)
disc:scale(0.7, 0.7, 0.7)
disc:rotate('x', 50)
disc:rotate('y', 30)
disc:translate(1.7, 0.4, -4.0)
root:add_child(disc)

key = gr.light({-5, 9, 7}, {0.85, 0.85, 0.85}, {1, 0, 0})
fill = gr.light({6, 4, 6}, {0.3, 0.3, 0.35}, {1, 0, 0})
gr.render(root, 'csg.png', 512, 320, {0, 2.4, 6.5}, {0, -0.32, -1}, {0, 1, 0}, 45,
          {0.3, 0.3, 0.3}, {key, fill})
