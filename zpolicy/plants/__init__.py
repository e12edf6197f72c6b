"""MuJoCo plants, one module each with its MJCF model beside it."""
