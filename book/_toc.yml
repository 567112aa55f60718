format: jb-book
root: index
chapters:
  - file: model
  - file: observations
  - file: training
  - file: results
  - file: conclusions
  - file: appendix
