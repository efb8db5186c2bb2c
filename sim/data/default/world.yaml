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
    at: {x: 0.202, y: 2.206}
    role: gargamel
    prefers: {hair_length: long, hair_colour: dark}
    approves: [ana, cilka, eva]
  - name: ana
    face: 40
    at: {x: -1.743, y: -1.046}
    role: woman
    hair: {length: long, colour: dark}
    favourite_colour: red
    will_marry: false
  - name: berta
    face: 7
    at: {x: -1.922, y: 2.731}
    role: woman
    hair: {length: short, colour: bright}
    favourite_colour: green
    will_marry: true
  - name: cilka
    face: 63
    at: {x: -2.773, y: -0.323}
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
    at: {x: 2.827, y: -1.777}
    role: woman
    hair: {length: long, colour: dark}
    favourite_colour: green
    will_marry: true

rings:
  - colour: green
    at: {x: 1.527, y: 2.821}
    height: 0.4
  - colour: red
    at: {x: -2.835, y: 2.076}
    height: 0.38
  - colour: blue
    at: {x: -0.427, y: -2.792}
    height: 0.42
  - colour: black
    at: {x: 0.787, y: -1.78}
    height: 0.4
  - colour: white
    at: {x: -1.919, y: 0.69}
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
    at: {x: 1.922, y: -2.731}
  - image: "nonface:3"
    at: {x: -0.773, y: 2.761}
  - image: "nonface:57"
    at: {x: 2.774, y: 0.273}
