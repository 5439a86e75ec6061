step: 0.001
masses:
  - name: "unterminated
