format: jb-book
root: book/intro
parts:
  - caption: Reproducing the paper
    chapters:
      - file: book/01_planar
      - file: book/02_kr6_model
      - file: book/03_ga_calibration
      - file: book/04_network_robot
      - file: book/05_ga_networks
      - file: book/06_data_density
  - caption: Real measurements and beyond
    chapters:
      - file: book/07_real_ur10
      - file: book/07b_real_data_studies
      - file: book/08_beyond_the_paper
      - file: book/09_summary
      - file: book/howto_own_robot
  - caption: Back matter
    chapters:
      - file: book/10_appendix
      - file: book/api
        sections:
          - file: book/api/top
          - file: book/api/kinematics
          - file: book/api/data
          - file: book/api/ga
          - file: book/api/nn
          - file: book/api/calibration
          - file: book/api/guards
          - file: book/api/parallel
          - file: book/api/paper
      - file: book/references
