# Every parameter of the experiment. Units and ranges: workflow/schemas/config.schema.yaml.
seed: 1

mesh:
  width: 2.8          # model units, x extent of the lips
  height: 2.35        # model units, y extent of the lips
  depth: 1.2          # model units, front-to-back lip thickness at the centre
  opening: 0.14       # model units, half-height of the mouth opening at rest
  strip_length: 3.85  # model units, how far the strip reaches back into the mouth
  E_default: 1.0      # Young's modulus of ordinary faces (paper: 1.0)
  E_ridge: 2.0        # inside-ridge faces (paper: twice the default)
  E_strip: 0.05       # low-stiffness strip into the oral cavity
  nu: 0.01            # Poisson's ratio (paper: 0.01)
