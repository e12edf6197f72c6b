kind: ball_interception
