# the bundled default world; written by tools/make_default_world.py
format: 1
name: default
map: map.yaml
wall_height: 0.5
time_budget: 900

robot:
  start: {x: 0.118, y: -0.697, yaw: 1.597}
  initial_guess: {x: 0.302, y: -0.832, yaw: 1.687}

people:
  - name: gargamel
    face: 12
    at: {x: 0.208, y: 2.006}
    role: gargamel
    prefers: {hair_length: long, hair_colour: dark}
    approves: [ana, cilka, eva]
  - name: ana
    face: 40
    at: {x: -1.738, y: -1.246}
    role: woman
    hair: {length: long, colour: dark}
    favourite_colour: red
    will_marry: false
  - name: berta
    face: 7
    at: {x: -2.072, y: 2.727}
    role: woman
    hair: {length: short, colour: bright}
    favourite_colour: green
    will_marry: true
  - name: cilka
    face: 63
    at: {x: -2.776, y: -0.173}
    role: woman
    hair: {length: long, colour: dark}
    favourite_colour: yellow
    will_marry: true
  - name: dora
    face: 25
    at: {x: 2.737, y: 1.672}
    role: woman
    hair: {length: long, colour: dark}
    favourite_colour: blue
    will_marry: true
  - name: eva
    face: 88
    at: {x: 2.831, y: -1.927}
    role: woman
    hair: {length: long, colour: dark}
    favourite_colour: green
    will_marry: true

rings:
  - colour: green
    at: {x: 1.527, y: 2.821}
    height: 0.4
  - colour: red
    at: {x: -2.831, y: 1.927}
    height: 0.38
  - colour: blue
    at: {x: -0.427, y: -2.792}
    height: 0.42
  - colour: black
    at: {x: 0.792, y: -1.98}
    height: 0.4
  - colour: white
    at: {x: -2.019, y: 0.687}
    height: 0.35

cylinders:
  - colour: green
    at: {x: 1.589, y: 0.442}
  - colour: yellow
    at: {x: -0.353, y: -1.81}
  - colour: red
    at: {x: -1.652, y: 1.957}
  - colour: blue
    at: {x: -0.4, y: -0.01}

posters:
  - image: "ring:yellow"
    at: {x: 2.072, y: -2.727}
  - image: "nonface:3"
    at: {x: -0.318, y: 2.192}
  - image: "nonface:57"
    at: {x: 2.779, y: 0.073}
