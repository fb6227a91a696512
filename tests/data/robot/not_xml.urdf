<robot name='x'><link name='a'>
 this is not closed
