# unclosed bracket: not valid YAML
name: malformed
urdf: fivebar_tree.urdf
actuated: [q1, q2
platform: {joints: [x, y]}
