robot: {anchors_mm: [[0,0],[1,0],[1,1],[0,1]], home_mm: [5, 5]}
drives: {microsteps: 999}
