<robot name="one"><link name="only"/></robot>
