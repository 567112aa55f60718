$schema: "https://json-schema.org/draft/2020-12/schema"
description: Parameters of the lipphys experiment. Every key is required.
type: object
additionalProperties: false
required: [seed, mesh]
properties:
  seed:
    description: Top-level seed; every stage derives its own numpy Generator stream from it.
    type: integer
    minimum: 0
  mesh:
    description: The initial lip mesh and its material (paper section 2).
    type: object
    additionalProperties: false
    required: [width, height, depth, opening, strip_length, E_default, E_ridge, E_strip, nu]
    properties:
      width: {description: "x extent of the lips [model units]", type: number, exclusiveMinimum: 0, maximum: 100}
      height: {description: "y extent of the lips [model units]", type: number, exclusiveMinimum: 0, maximum: 100}
      depth: {description: "front-to-back lip thickness at the centre [model units]", type: number, exclusiveMinimum: 0, maximum: 100}
      opening: {description: "half-height of the mouth opening at rest [model units]", type: number, exclusiveMinimum: 0, maximum: 10}
      strip_length: {description: "z reach of the strip into the oral cavity [model units]", type: number, exclusiveMinimum: 0, maximum: 100}
      E_default: {description: "Young's modulus of default faces [dimensionless, paper 1.0]", type: number, exclusiveMinimum: 0}
      E_ridge: {description: "Young's modulus of inside-ridge faces [dimensionless, paper 2.0]", type: number, exclusiveMinimum: 0}
      E_strip: {description: "Young's modulus of the strip faces [dimensionless]", type: number, exclusiveMinimum: 0}
      nu: {description: "Poisson's ratio [dimensionless, paper 0.01]", type: number, minimum: 0, exclusiveMaximum: 0.5}
