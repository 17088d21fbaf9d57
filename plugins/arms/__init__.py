"""Built-in arms that more than one chapter uses: the velocity-controlled arm (sim, and MoveIt Servo over rosbridge)."""
